"""The coconut dance's rules (SPEC §2), apart from the bodies.

Won: the released ball's lowest point rises above the top of the robot (out of reach): the
highest point of its segment axes, its top joint end (n_joints * segment_length when straight).
Lost: the released ball touches the floor (the coconut is dropped). Either ends the episode.
Fitness (SPEC §6): the ball's rise over the episode, h_final - h_release, if positive, else 0.
Wave activity: how much the robot bent, the measure both experiments compare.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anc_cli.config import WorldConfig

WON, LOST = "won", "lost"
FLOOR_Y = 0.0  # m: the floor's top (the arena's floor segment, sim.bodies.add_arena)
FLOOR_CONTACT = 0.002  # m: a ball whose lowest point is this close to the floor touches it


SQUEEZE_RANGE = (0.012, 0.06)  # m of foot push-back: beside a straight robot the ball was held
# at every squeeze the wide-habit bots made (48 partners, 1.2-6 cm; a 23 cm one dropped it)


def squeeze_word(compression: float) -> str:
    """How a squeeze of ``compression`` m sits in :data:`SQUEEZE_RANGE`: shallow, in range,
    or deep."""
    low, high = SQUEEZE_RANGE
    return "shallow" if compression < low else ("deep" if compression > high else "in range")


def outcome(ball_y: float, robot_top: float, cfg: WorldConfig) -> str | None:
    """``won``, ``lost`` or None (play on) for a released ball centred at height ``ball_y`` (m)
    beside a robot whose top is at ``robot_top`` (m)."""
    lowest = ball_y - cfg.ball_radius
    if lowest > robot_top:
        return WON
    if lowest < FLOOR_Y + FLOOR_CONTACT:
        return LOST
    return None


def exit_height(cfg: WorldConfig) -> float:
    """The gap's exit, m: a ball centred above it is out of the straight robot's reach (its
    top, ``robot_height``, plus the radius). No game still in play has its ball's
    centre above it; a won one has, by up to one tick of flight (the game is judged once a
    tick)."""
    return cfg.robot_height + cfg.ball_radius


def fitness(release_height: float, final_height: float) -> float:
    """The paper's fitness: the ball's rise, m, floored at 0."""
    return max(0.0, final_height - release_height)


def wave_activity(outputs: np.ndarray) -> float:
    """How much the robot bends: mean |u - 0.5| over joints and ticks of ``outputs``
    (T, n) muscle commands. 0 is straight; the pretrained bump inside the body gives 0.25."""
    return float(np.mean(np.abs(np.asarray(outputs) - 0.5))) if len(outputs) else 0.0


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
        return self.outcome == WON

    @property
    def rise(self) -> float:
        """Ball height at the end minus at release, m."""
        return self.final_height - self.release_height

    @property
    def fitness(self) -> float:
        return fitness(self.release_height, self.final_height)

    def summary(self) -> dict:
        return {"outcome": self.outcome, "won": self.won, "ticks": self.ticks,
                "release_tick": self.release_tick, "rise_m": self.rise,
                "max_height_m": self.max_height, "fitness": self.fitness,
                "wave_activity": self.wave_activity}
