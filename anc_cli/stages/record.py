"""Playing the coconut dance live: the world in real time, the player's keys as the human.

:class:`LiveGame` is one recorded game, tick by tick, with no clock and no terminal: it takes
the held keys and a release flag each tick, plays the tick through the world's tick loop
(:class:`anc_cli.sim.episode.Episode`, the one replays and evaluations use) and keeps the
trace. :func:`play_live` runs a game
at the control rate against a clock, reading keys from a keyboard and showing frames through a
callback; the CLI gives it the terminal and the rich picture, the tests a script.

A game is never stopped by its outcome: like the bots, the player plays until the time is up
or ``q``, so the trace has its full length for evolution. The outcome, its tick and the ball at
that moment are kept: replaying the trace with the same controller reproduces them exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.baselines import make_baseline
from anc_cli.sim.episode import Controller, Episode
from anc_cli.sim.trace import Trace
from anc_cli.sim.wall import IDLE, HumanAction
from anc_cli.sim.world import World
from anc_cli.stages.replay import evolved_robot
from anc_cli.view.keys import HeldKeys


class Keyboard(Protocol):
    def poll(self) -> list[str]:
        """Key names that arrived since the last poll (see :mod:`anc_cli.view.keys`)."""
        ...


class Clock(Protocol):
    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class WallClock:
    """Real time."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        time.sleep(seconds)


class Ticker:
    """The pacing of every live game (the terminal's and the browser's): deadlines ``start +
    k * dt`` (s, on the caller's clock). :meth:`wait` says how long until tick k's,
    :meth:`tick` counts tick k played: late when over ``dt`` past its deadline. A late tick
    is played at once, so a short stall is caught up and the game's clock keeps to the
    wall's; one over ``max_behind`` s behind (the machine stalled) moves the deadlines on
    instead of racing through a burst of ticks. :meth:`rebase` starts the deadlines again
    from now (after a pause)."""

    def __init__(self, start: float, dt: float, max_behind: float = 0.25) -> None:
        self.start, self.dt, self.max_behind = start, dt, max_behind
        self.ticks, self.late, self.stalls = 0, 0, 0
        self.intervals: list[float] = []  # s between the ticks as played
        self._last: float | None = None

    def due(self) -> float:
        """The deadline of the next tick (s)."""
        return self.start + self.ticks * self.dt

    def wait(self, now: float) -> float:
        return max(0.0, self.due() - now)

    def tick(self, now: float) -> None:
        behind = now - self.due()
        if behind > self.dt:
            self.late += 1
        if behind > self.max_behind:
            self.stalls += 1
            self.start += behind  # this tick's deadline is now: no burst to catch up
        if self._last is not None:
            self.intervals.append(now - self._last)
        self._last = now
        self.ticks += 1

    def rebase(self, now: float) -> None:
        """The next tick is due at ``now`` (the time paused is not caught up)."""
        self.start = now - self.ticks * self.dt
        self._last = None

    def interval_ms(self) -> dict[str, float | None]:
        """The intervals between ticks: median, 99th percentile and largest, ms."""
        if not self.intervals:
            return {"median": None, "p99": None, "max": None}
        ms = 1000.0 * np.array(self.intervals)
        return {"median": round(float(np.median(ms)), 2),
                "p99": round(float(np.percentile(ms, 99)), 2), "max": round(float(ms.max()), 2)}


@dataclass
class GameEnd:
    """Where the game stood when it was decided (or at the last tick)."""

    outcome: str | None
    tick: int
    ball: tuple[float, float]  # ball centre, m


def player_robot(artefact: Path | None, baseline: str = "straight",
                 world: WorldConfig | None = None) -> tuple[Controller, WorldConfig, str]:
    """The robot to play beside: the best of an evolution run with that evaluation's noise
    (as ``anc replay ARTEFACT`` runs it, in its own world), else a baseline in ``world``
    (default: the shipped world). Returns it, its world and a name."""
    if artefact is None:
        cfg = world or WorldConfig()
        return make_baseline(baseline, cfg), cfg, baseline
    chosen = evolved_robot(artefact)
    return chosen.controller(), chosen.problem.trace.world, f"anc:{artefact}"


class Player:
    """The human of a live game: the keys the loop saw this tick (:meth:`LiveGame.step`)."""

    def __init__(self) -> None:
        self.action, self.release = IDLE, False

    def act(self, world: World) -> tuple[HumanAction, bool]:
        return self.action, self.release


class LiveGame:
    """One game beside ``controller``; ``step(action, release)`` plays one tick."""

    def __init__(self, world: World, controller: Controller, max_ticks: int) -> None:
        self.world, self.controller, self.max_ticks = world, controller, max_ticks
        self.player = Player()
        self.episode = Episode(world, self.player, controller)
        self.actions: list[tuple[int, int]] = []
        self.end: GameEnd | None = None
        self.outputs = np.full(world.cfg.n_joints, 0.5)  # the last tick's muscle commands u

    @property
    def over(self) -> bool:
        return self.world.tick >= self.max_ticks

    def step(self, action: HumanAction, release: bool) -> None:
        """One tick with the held keys' ``action``; ``release`` lets the ball go (once)."""
        world = self.world
        self.player.action, self.player.release = action, release
        self.outputs, _ = self.episode.step()
        self.actions.append((action.move, action.bend))
        if world.outcome is not None and self.end is None:
            self.end = GameEnd(world.outcome, world.tick, _ball(world))

    def result(self) -> GameEnd:
        """The decided game, or where it stands now."""
        return self.end or GameEnd(None, self.world.tick, _ball(self.world))

    def trace(self, producer: str = "human") -> Trace:
        keys = np.array(self.actions, dtype=np.int8).reshape(-1, 2)
        return Trace(move=keys[:, 0].copy(), bend=keys[:, 1].copy(),
                     release_tick=self.world.release_tick, ball_start=self.world.ball_start,
                     producer=producer, world=self.world.cfg)


def _ball(world: World) -> tuple[float, float]:
    x, y = world.ball_position()
    return (float(x), float(y))


Show = Callable[[LiveGame, set[str], bool], None]  # (game, held keys, paused)


def play_live(game: LiveGame, keyboard: Keyboard, show: Show, clock: Clock | None = None,
              frame_every: int = 2, held: HeldKeys | None = None) -> str:
    """Play ``game`` in real time until its time is up or the player quits.

    Each control tick: poll the keys (``release`` lets the ball go, ``pause`` toggles the
    pause, ``quit`` ends), then step the world with the held keys' action. Every
    ``frame_every`` ticks (and while paused) ``show`` draws. A slow frame makes the next ticks
    catch up, so game time keeps to the clock (:class:`Ticker`, the browser's pacing too).
    Returns why it ended: ``time`` or ``quit``.
    """
    clock = clock or WallClock()
    held = held or HeldKeys()
    paused = False
    ticker = Ticker(clock.now(), game.world.cfg.control_dt)
    while not game.over:
        now = clock.now()
        release = False
        for key in keyboard.poll():
            if key == "quit":
                show(game, held.held(now), paused)
                return "quit"
            if key == "pause":
                paused = not paused
            elif key == "release":
                release = True
            else:
                held.press(key, now)
        if paused:
            show(game, set(), paused)
            clock.sleep(0.05)
            ticker.rebase(clock.now())
            continue
        ticker.tick(now)
        game.step(held.action(now), release)
        if game.world.tick % frame_every == 0:
            show(game, held.held(now), paused)
        wait = ticker.wait(clock.now())
        if wait > 0:
            clock.sleep(wait)
    show(game, set(), False)
    return "time"
