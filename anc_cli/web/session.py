"""One browser game, with no web library: the partner, the clock, the held keys, the frames
the page draws, and the saved trace.

:class:`PlaySession` steps a :class:`anc_cli.stages.record.LiveGame` at the control rate by a
:class:`Ticker`, whose deadlines are ``start + k * dt`` (a late tick is played at once, to catch
up, and counted: the clock never drifts). The keys are what the page last said is held
(:meth:`PlaySession.hold`), applied at each tick. When the game ends (its time is up, or the
connection drops: an unfinished game) :meth:`PlaySession.save` writes it atomically as a
``trace`` artefact (producer ``human``) that also records the partner, the outcome the page
showed, the instruction, who played and the round-trip times measured during the game.
"""

from __future__ import annotations

import secrets
import statistics
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.game import SQUEEZE_RANGE, squeeze_word
from anc_cli.sim.wall import HumanAction
from anc_cli.sim.world import World, default_ball_start
from anc_cli.stages.record import LiveGame, player_robot
from anc_cli.store.trace import write_trace
from anc_cli.view.scene import view_box

HOLDABLE = ("left", "right", "up", "down")
COUNTDOWN_S = 3  # s


@dataclass(frozen=True)
class Partner:
    """A robot a person can play beside: a baseline (``artefact`` None) or an evolved run."""

    id: str  # what the page names it by (never a path)
    name: str
    artefact: Path | None = None
    baseline: str = "straight"

    def describe(self) -> dict[str, str]:
        return {"id": self.id, "name": self.name}


def partners_in(robots: Path | None, baselines: tuple[str, ...] = ("straight", "wave")
                ) -> list[Partner]:
    """The baselines, then every evolution artefact in ``robots`` (sorted by name); an id is
    ``baseline:NAME`` or ``robot:STEM``."""
    found = [Partner(f"baseline:{name}", f"{name} (baseline)", None, name) for name in baselines]
    if robots is not None:
        from anc_cli.store.format import read_header

        for path in sorted(robots.glob("*.h5")):
            try:
                kind = read_header(path)["anc_kind"]
            except Exception:  # not an artefact: not a partner  # noqa: BLE001
                continue
            if kind == "evolution":
                found.append(Partner(f"robot:{path.stem}", path.stem, path))
    return found


class Ticker:
    """Deadlines ``start + k * dt`` (s, on ``clock``'s time): :meth:`wait` says how long until
    tick k's, :meth:`tick` counts tick k played (late when over ``dt`` past its deadline)."""

    def __init__(self, start: float, dt: float) -> None:
        self.start, self.dt = start, dt
        self.ticks, self.late = 0, 0
        self.intervals: list[float] = []  # s between the ticks as played
        self._last: float | None = None

    def wait(self, now: float) -> float:
        return max(0.0, self.start + self.ticks * self.dt - now)

    def tick(self, now: float) -> None:
        if now - (self.start + self.ticks * self.dt) > self.dt:
            self.late += 1
        if self._last is not None:
            self.intervals.append(now - self._last)
        self._last = now
        self.ticks += 1

    def interval_ms(self) -> dict[str, float | None]:
        """The intervals between ticks: median, 99th percentile and largest, ms."""
        if not self.intervals:
            return {"median": None, "p99": None, "max": None}
        ms = 1000.0 * np.array(self.intervals)
        return {"median": round(float(np.median(ms)), 2),
                "p99": round(float(np.percentile(ms, 99)), 2), "max": round(float(ms.max()), 2)}


@dataclass
class GameRecord:
    """What the saved trace records besides the keys."""

    player: str
    partner: Partner
    instruction: str
    round_trips_ms: list[float] = field(default_factory=list)
    dropped_messages: int = 0


class PlaySession:
    """One game of one player beside ``partner`` for ``seconds``, saved into ``out_dir``."""

    def __init__(self, partner: Partner, seconds: float, out_dir: Path, player: str,
                 instruction: str = "", world: WorldConfig | None = None) -> None:
        robot, cfg, _ = player_robot(partner.artefact, partner.baseline, world)
        self.cfg = cfg
        self.world = World(cfg, default_ball_start(cfg))
        self.game = LiveGame(self.world, robot, round(seconds / cfg.control_dt))
        self.record = GameRecord(player, partner, instruction)
        self.out_dir = out_dir
        self.held: set[str] = set()
        self.release_asked = False
        self.saved: Path | None = None

    # ------------------------------------------------------------------ keys
    def hold(self, keys: list[str]) -> None:
        """The keys the page says are held now (of two opposite ones, neither)."""
        self.held = {key for key in keys if key in HOLDABLE}

    def release(self) -> None:
        """Let the ball go at the next tick."""
        self.release_asked = True

    def action(self) -> HumanAction:
        move = (-1 if "left" in self.held else 0) + (1 if "right" in self.held else 0)
        bend = (1 if "up" in self.held else 0) + (-1 if "down" in self.held else 0)
        return HumanAction(move, bend)

    # ------------------------------------------------------------------ ticks
    def step(self) -> None:
        """Play one tick with the keys held now."""
        self.game.step(self.action(), self.release_asked)
        self.release_asked = False

    @property
    def over(self) -> bool:
        return self.game.over

    def frame(self) -> dict[str, Any]:
        """What the page draws this tick: the segments' poses (x, y in m, angle in rad; the
        robot's 16 then the wall's, flat), the ball, the muscle commands u, the status line's
        numbers and the outcome once decided. (Poses, not segment ends: a third less to encode
        and send, 60 times a second a player.)"""
        world = self.world
        wall = world.wall_state()
        compression = float(wall["compression"])
        end = self.game.end
        return {
            "type": "frame", "tick": world.tick, "t": round(world.time, 3),
            "robot": np.round(world.robot_poses(), 4).ravel().tolist(),
            "wall": np.round(world.wall_poses(), 4).ravel().tolist(),
            "ball": np.round(world.ball_position(), 4).tolist(),
            "u": np.round(self.game.outputs, 3).tolist(),
            "bulge": round(float(wall["bulge_size"]), 3),
            "squeeze_cm": round(100 * compression, 2), "squeeze": squeeze_word(compression),
            "released": bool(world.released),
            "outcome": None if end is None else end.outcome,
            "decided_t": None if end is None else round(end.tick * self.cfg.control_dt, 2),
        }

    def world_info(self) -> dict[str, Any]:
        """The frame's fixed parts: the picture's box, sizes, the exit and floor, the range."""
        box, cfg = view_box(self.cfg), self.cfg
        return {"box": [box.x0, box.x1, box.y0, box.y1], "ball_radius": cfg.ball_radius,
                "segment_width": cfg.segment_width, "segment_length": cfg.segment_length,
                "n_joints": cfg.n_joints,
                "exit_height": (cfg.n_joints + 1) * cfg.segment_length,
                "squeeze_range_cm": [100 * v for v in SQUEEZE_RANGE],
                "seconds": self.game.max_ticks * cfg.control_dt, "dt": cfg.control_dt}

    # ------------------------------------------------------------------ the end
    def save(self, finished: bool, ticker: Ticker | None = None) -> Path | None:
        """Write the game (atomically) as a trace artefact; None when no tick was played."""
        if not self.game.actions or self.saved is not None:
            return self.saved
        trace = self.game.trace("human")
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
        path = self.out_dir / f"game-{stamp}-{self.record.player}-{secrets.token_hex(3)}.h5"
        self.saved = write_trace(path, trace, seed=0, played=self.played(finished, ticker))
        return self.saved

    def played(self, finished: bool, ticker: Ticker | None) -> dict[str, Any]:
        """The game's record: partner, outcome shown, instruction, player, timing."""
        end, record = self.game.end, self.record
        trips = record.round_trips_ms
        return {
            "partner": record.partner.id, "partner_name": record.partner.name,
            "partner_artefact": None if record.partner.artefact is None
            else str(record.partner.artefact),
            "outcome": None if end is None else end.outcome,
            "decided_tick": None if end is None else end.tick,
            "finished": finished, "instruction": record.instruction, "player": record.player,
            "round_trip_ms": {"count": len(trips),
                              "median": statistics.median(trips) if trips else None,
                              "max": max(trips) if trips else None, "samples": trips[:600]},
            "ticks_played": self.world.tick,
            "late_ticks": None if ticker is None else ticker.late,
            "tick_interval_ms": None if ticker is None else ticker.interval_ms(),
            "dropped_messages": record.dropped_messages,
        }
