"""The tick loop: one game of a world, a human and a controller, tick by tick (SPEC §2).

Every game anc plays steps through :meth:`Episode.step`: replays and evolution's evaluations
(:func:`play_trace`), the bots (:func:`anc_cli.sim.bots.record_bot`), pretraining's contacts
and the live game, which only adds a clock and a keyboard around it
(:mod:`anc_cli.stages.record`). One tick is:

1. the human acts: its keys (move, bend) and whether it lets the ball go now;
2. the ball is released, if so;
3. the controller reads the world and gives the muscle commands u (n_joints,) in [0, 1];
4. the world steps one control tick (``substeps`` physics steps) with u and the keys.

:func:`run_episode` plays up to ``ticks`` ticks, or, with ``stop_at_outcome``, until the game
is won or lost.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim import game
from anc_cli.sim.game import EpisodeResult
from anc_cli.sim.trace import NoRelease, Trace, TracePlayer
from anc_cli.sim.wall import HumanAction
from anc_cli.sim.world import World


class Controller(Protocol):
    """The robot's side: muscle commands u, shape (n_joints,) in [0, 1], from the world."""

    name: str

    def act(self, world: World) -> np.ndarray: ...


class Human(Protocol):
    """The human's side: this tick's keys and whether to release the ball now."""

    def act(self, world: World) -> tuple[HumanAction, bool]: ...


class Episode:
    """One game being played; :meth:`step` plays one tick and keeps what the result needs."""

    def __init__(self, world: World, human: Human, controller: Controller) -> None:
        self.world, self.human, self.controller = world, human, controller
        self.release_height = world.ball_start[1]
        self.max_height = self.release_height
        self._released_outputs: list[np.ndarray] = []  # (T', n) u from the release on

    def step(self) -> tuple[np.ndarray, HumanAction]:
        """Play one tick (the module's steps 1-4); returns the muscle commands and the keys."""
        world = self.world
        action, release = self.human.act(world)
        if release:
            world.release()
        outputs = self.controller.act(world)
        world.step(outputs, action)
        height = world.ball_height()
        if world.released:
            self.max_height = max(self.max_height, height)
            self._released_outputs.append(np.array(outputs, dtype=float))
        return outputs, action

    def result(self) -> EpisodeResult:
        """How the game stands now (its end, once it is over)."""
        world = self.world
        final = world.ball.position.y if world.released else self.release_height
        return EpisodeResult(outcome=world.outcome, ticks=world.tick,
                             release_tick=world.release_tick,
                             release_height=self.release_height, final_height=float(final),
                             max_height=float(self.max_height),
                             wave_activity=game.wave_activity(np.array(self._released_outputs)))


OnTick = Callable[[World, np.ndarray, HumanAction], None]
"""Called after every tick with the world, the muscle commands and the keys."""


def run_episode(world: World, human: Human, controller: Controller, ticks: int,
                stop_at_outcome: bool = True, on_tick: OnTick | None = None) -> EpisodeResult:
    """Play ``ticks`` control ticks (fewer if the game ends and ``stop_at_outcome``)."""
    episode = Episode(world, human, controller)
    for _ in range(ticks):
        outputs, action = episode.step()
        if on_tick is not None:
            on_tick(world, outputs, action)
        if stop_at_outcome and world.outcome is not None:
            break
    return episode.result()


def play_trace(trace: Trace, controller: Controller, on_tick: OnTick | None = None,
               with_ball: bool = True) -> EpisodeResult:
    """Play ``trace`` with ``controller`` in the trace's world from t = 0 until it ends (SPEC
    §8: a replay, and every evaluation of evolution).

    ``with_ball=False`` plays the human's keys with no ball in reach: it waits, never released,
    on the floor at the arena's far end (out of every sensor's range), so the robot runs on its
    own activity alone for the trace's whole length."""
    if with_ball:
        world, human = World(trace.world, trace.ball_start), TracePlayer(trace)
    else:
        world, human = World(trace.world, parked_ball(trace.world)), NoRelease(trace)
    return run_episode(world, human, controller, trace.ticks, on_tick=on_tick)


def parked_ball(cfg: WorldConfig) -> tuple[float, float]:
    """A ball position far from the robot: on the floor by the arena's far wall."""
    return (cfg.arena_right - cfg.ball_radius - 0.02, cfg.ball_radius + 0.001)
