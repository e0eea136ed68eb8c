"""One episode: a world, a human (a trace player or a bot) and a controller, tick by tick.

Each tick: the human acts (and may release the ball), the controller reads the world and sets
the muscles, the world steps. The episode ends after ``ticks`` ticks, or, with
``stop_at_outcome``, the moment the game is won or lost (SPEC §2).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from anc_cli.baselines import Controller
from anc_cli.world import game
from anc_cli.world.human import HumanAction
from anc_cli.world.world import World


class Human(Protocol):
    def act(self, world: World) -> tuple[HumanAction, bool]: ...


@dataclass(frozen=True)
class EpisodeResult:
    """How an episode went. Heights are the ball centre's, m."""

    outcome: str | None  # "won", "lost" or None (time ran out)
    ticks: int
    release_tick: int | None
    release_height: float
    final_height: float
    max_height: float
    wave_activity: float = 0.0  # mean |u - 0.5| from the release on (see wave_activity)

    @property
    def won(self) -> bool:
        return self.outcome == game.WON

    @property
    def rise(self) -> float:
        """Ball height at the end minus at release, m."""
        return self.final_height - self.release_height

    @property
    def fitness(self) -> float:
        return game.fitness(self.release_height, self.final_height)

    def summary(self) -> dict:
        return {"outcome": self.outcome, "won": self.won, "ticks": self.ticks,
                "release_tick": self.release_tick, "rise_m": self.rise,
                "max_height_m": self.max_height, "fitness": self.fitness,
                "wave_activity": self.wave_activity}


def wave_activity(outputs: np.ndarray) -> float:
    """How much the robot bends: mean |u - 0.5| over joints and ticks of ``outputs``
    (T, n) muscle commands. 0 is straight; the pretrained bump inside the body gives 0.25."""
    return float(np.mean(np.abs(np.asarray(outputs) - 0.5))) if len(outputs) else 0.0


OnTick = Callable[[World, np.ndarray, HumanAction], None]


def run_episode(world: World, human: Human, controller: Controller, ticks: int,
                stop_at_outcome: bool = True, on_tick: OnTick | None = None) -> EpisodeResult:
    """Play ``ticks`` control ticks (fewer if the game ends and ``stop_at_outcome``)."""
    release_height = world.ball_start[1]
    max_height = release_height
    released_outputs = []  # (T', n) the muscle commands from the release on
    for _ in range(ticks):
        action, release = human.act(world)
        if release:
            world.release()
        outputs = controller.act(world)
        world.step(outputs, action)
        height = world.ball.position.y
        if world.released:
            max_height = max(max_height, height)
            released_outputs.append(np.array(outputs, dtype=float))
        if on_tick is not None:
            on_tick(world, outputs, action)
        if stop_at_outcome and world.outcome is not None:
            break
    final = world.ball.position.y if world.released else release_height
    return EpisodeResult(outcome=world.outcome, ticks=world.tick, release_tick=world.release_tick,
                         release_height=release_height, final_height=float(final),
                         max_height=float(max_height),
                         wave_activity=wave_activity(np.array(released_outputs)))
