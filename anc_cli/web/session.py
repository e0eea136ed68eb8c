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

import asyncio
import itertools
import secrets
import statistics
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.game import SQUEEZE_RANGE, squeeze_word
from anc_cli.sim.wall import HumanAction
from anc_cli.sim.world import World, default_ball_start
from anc_cli.stages.record import LiveGame, Ticker
from anc_cli.store.trace import write_trace
from anc_cli.view.keys import HOLDABLE, action_of
from anc_cli.view.scene import frame_geometry
from anc_cli.web.partners import Partner

COUNTDOWN_S = 3  # s


@dataclass
class GameRecord:
    """What the saved trace records besides the keys."""

    player: str
    partner: Partner
    instruction: str
    round_trips_ms: list[float] = field(default_factory=list)
    dropped_messages: int = 0
    wait_s: float | None = None  # from the page's last game's end to this one's first frame


class PlaySession:
    """One game of one player beside ``partner`` for ``seconds``, saved into ``out_dir``."""

    def __init__(self, partner: Partner, seconds: float, out_dir: Path, player: str,
                 instruction: str = "", world: WorldConfig | None = None) -> None:
        robot, cfg = partner.play(world)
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
        return action_of(self.held)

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
        cfg = self.cfg
        return {**frame_geometry(cfg), "n_joints": cfg.n_joints,
                "squeeze_range_cm": [100 * v for v in SQUEEZE_RANGE],
                "seconds": self.game.max_ticks * cfg.control_dt, "dt": cfg.control_dt}

    # ------------------------------------------------------------------ the end
    def save(self, finished: bool, ticker: Ticker | None = None) -> Path | None:
        """Write the game (atomically) as a trace artefact; None when no tick was played."""
        if not self.game.actions or self.saved is not None:
            return self.saved
        trace, record = self.game.trace("human"), self.record
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
        path = self.out_dir / f"game-{stamp}-{self.record.player}-{secrets.token_hex(3)}.h5"
        inputs = [] if record.partner.robot is None else [record.partner.robot.ref()]
        self.saved = write_trace(path, trace, seed=0, played=self.played(finished, ticker),
                                 inputs=inputs)
        return self.saved

    def played(self, finished: bool, ticker: Ticker | None) -> dict[str, Any]:
        """The game's record: partner, outcome shown, instruction, player, timing."""
        end, record = self.game.end, self.record
        trips = record.round_trips_ms
        return {
            "partner": record.partner.id, "partner_name": record.partner.name,
            "partner_artefact": None if record.partner.robot is None
            else str(record.partner.robot.path),
            "partner_sha256": None if record.partner.robot is None
            else record.partner.robot.sha256,
            "outcome": None if end is None else end.outcome,
            "decided_tick": None if end is None else end.tick,
            "finished": finished, "instruction": record.instruction, "player": record.player,
            "round_trip_ms": {"count": len(trips),
                              "median": statistics.median(trips) if trips else None,
                              "max": max(trips) if trips else None, "samples": trips[:600]},
            "ticks_played": self.world.tick,
            "late_ticks": None if ticker is None else ticker.late,
            "tick_interval_ms": None if ticker is None else ticker.interval_ms(),
            "dropped_messages": record.dropped_messages, "wait_s": record.wait_s,
            **self.figures(),
        }

    def figures(self) -> dict[str, float]:
        """The game's ball top height (m, from the release on: before it the ball is held
        where it was dropped) and the robot's wave amount (mean |u - 0.5| from the release)."""
        result = self.game.episode.result()
        return {"top_height_m": round(float(result.max_height), 4),
                "wave_activity": round(float(result.wave_activity), 4)}


async def save_game(session: PlaySession, finished: bool, ticker: Ticker | None,
                    keep) -> Path | None:
    """Save a game and keep it (``keep(path)``: its study row), in one thread call; a cancel
    while it runs waits for it to end, then goes on: the game is saved with its row, or
    neither (a cancel never lands between the two)."""
    def write() -> Path | None:
        path = session.save(finished, ticker)
        if path is not None:
            keep(path)
        return path

    saving = asyncio.ensure_future(asyncio.to_thread(write))
    try:
        return await asyncio.shield(saving)
    except asyncio.CancelledError:
        await asyncio.wait([saving])  # (the thread cannot be cut: the file and row are made)
        raise


@dataclass
class GameLink:
    """What one game keeps of its connection: its pings, unanswered ones pruned. The ids
    come from the connection's one count (``ids``), so a late pong of an earlier game is
    no ping of this one."""

    ids: Iterator[int] = field(default_factory=lambda: itertools.count(1))
    pings: dict[int, float] = field(default_factory=dict)  # id -> send time (monotonic s)

    def ping(self, now: float, keep_s: float = 10.0) -> int:
        """A new ping's id (pings unanswered for ``keep_s`` are forgotten)."""
        for old in [k for k, sent in self.pings.items() if now - sent > keep_s]:
            del self.pings[old]
        ping_id = next(self.ids)
        self.pings[ping_id] = now
        return ping_id

    def pong(self, ping_id: int, now: float) -> float | None:
        """The round trip of the answered ping, ms (None: not this game's, or forgotten)."""
        sent = self.pings.pop(ping_id, None)
        return None if sent is None else round(1000 * (now - sent), 2)
