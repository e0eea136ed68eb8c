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
    catch up, so game time keeps to the clock. Returns why it ended: ``time`` or ``quit``.
    """
    clock = clock or WallClock()
    held = held or HeldKeys()
    dt = game.world.cfg.control_dt
    paused = False
    next_tick = clock.now()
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
            next_tick = clock.now()
            continue
        game.step(held.action(now), release)
        if game.world.tick % frame_every == 0:
            show(game, held.held(now), paused)
        next_tick += dt
        wait = next_tick - clock.now()
        if wait > 0:
            clock.sleep(wait)
        elif wait < -0.25:  # far behind (the machine stalled): do not race to catch up
            next_tick = clock.now()
    show(game, set(), False)
    return "time"
