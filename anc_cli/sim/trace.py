"""Human traces (SPEC §7): the keys pressed each tick, the ball's start and release tick.

A trace is replayed open loop: the stored keys are pressed again whatever the robot does, as in
the paper ("use stored move"). Its world config is the world it was recorded in; a trace is only
replayed in that world. Traces are read and written by :mod:`anc_cli.store.trace`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.wall import HumanAction

if TYPE_CHECKING:
    from anc_cli.sim.world import World


@dataclass(frozen=True)
class Trace:
    """Keys per tick (``move`` and ``bend``, int8 arrays of equal length), release and origin."""

    move: np.ndarray
    bend: np.ndarray
    release_tick: int | None
    ball_start: tuple[float, float]
    producer: str  # "human" or "bot:low", "bot:high"
    world: WorldConfig

    @property
    def ticks(self) -> int:
        return len(self.move)

    @property
    def seconds(self) -> float:
        return self.ticks * self.world.control_dt

    def action(self, tick: int) -> HumanAction:
        return self.actions[tick]

    @cached_property
    def actions(self) -> list[HumanAction]:
        """Every tick's keys, made once (the nine possible actions, shared)."""
        table = {(m, b): HumanAction(m, b) for m in (-1, 0, 1) for b in (-1, 0, 1)}
        return [table[keys] for keys in zip(self.move.tolist(), self.bend.tolist(), strict=True)]


class TracePlayer:
    """Plays a stored trace back as the human: ``act(world)`` -> (action, release now?)."""

    def __init__(self, trace: Trace) -> None:
        self.trace = trace

    def act(self, world: World) -> tuple[HumanAction, bool]:
        tick = world.tick
        return self.trace.action(tick), tick == self.trace.release_tick


class NoRelease(TracePlayer):
    """A trace's keys with the release left out."""

    def act(self, world: World) -> tuple[HumanAction, bool]:
        return super().act(world)[0], False
