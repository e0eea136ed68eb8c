"""Frozen configuration dataclasses; their dicts go into every artefact made with them.

Units are SI (metres, kilograms, seconds, newtons); angles in degrees where the name says so.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class WorldConfig:
    """Every physical number of the robot universe (SPEC §2)."""

    # the robot: a worm of n_joints capsule segments stacked on a floor pivot at x = 0
    n_joints: int = 16
    segment_length: float = 0.10
    segment_width: float = 0.04
    segment_mass: float = 0.10
    armature: float = 30.0  # segment moment of inertia multiplier (10 rocked; docs/model.md)
    # muscles: a GearJoint per joint driving the relative angle to alpha*(2u-1)
    alpha_deg: float = 15.0
    muscle_error_bias: float = 0.05  # fraction of error left after 1 s (lag ~0.33 s)
    muscle_torque_scale: float = 2.0  # max torque = scale * static gravity load (graded)
    # the human's flexible wall: a taller chain on a foot in a groove on a moving base
    wall_joints: int = 20
    wall_start_x: float = 0.55  # base position at t = 0 (the foot rests at its groove's inner end)
    wall_min_x: float = 0.16  # closest the base comes to the robot
    wall_max_x: float = 1.0
    wall_speed: float = 0.20  # base speed while a move key is held, m/s
    foot_mass: float = 2.0
    foot_force: float = 15.0  # constant push of the foot toward the robot, N
    foot_damping: float = 20.0  # N s/m, relative to the base
    groove_length: float = 0.30
    bulge_joints: float = 10.0  # bulge length in joints (about half the wall)
    bulge_speed: float = 0.10  # m/s along the wall while a bend key is held
    bulge_grow_s: float = 1.0  # seconds for a bulge to grow to full size (and to relax)
    wave_joints: float = 8.0  # the robot's bump length in joints (see waveform.py)
    # the ball ("coconut")
    ball_radius: float = 0.10
    ball_mass: float = 0.20
    ball_friction: float = 0.4
    chain_friction: float = 0.3
    release_height: float = 0.90  # default release height of the ball centre, m
    # sensors
    sensor_range: float = 0.04  # rho: reading 1 - d/rho
    # arena
    arena_left: float = -1.2
    arena_right: float = 1.6
    arena_height: float = 4.0
    # time and solver
    control_dt: float = 1.0 / 60.0
    substeps: int = 12
    iterations: int = 10
    collision_slop: float = 0.0005
    gravity: float = 9.81

    def __post_init__(self) -> None:
        if self.n_joints < 3:
            raise ValueError(f"n_joints must be at least 3, got {self.n_joints}")
        if self.wall_joints < 3:
            raise ValueError(f"wall_joints must be at least 3, got {self.wall_joints}")
        if self.substeps < 1 or self.iterations < 1:
            raise ValueError("substeps and iterations must be positive")

    @property
    def robot_height(self) -> float:
        """Height of the straight robot's top, m."""
        return self.n_joints * self.segment_length

    @property
    def n_sensors(self) -> int:
        return 3 * self.n_joints

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ControllerConfig:
    """The neural controller's fixed wiring and timing (SPEC §2, §5); the wave baseline uses
    ``timing_period`` too. Weights here are not evolved (the chromosome is W3 and the wave
    generator's input weights)."""

    timing_period: int = 30  # control ticks per timing-generator step (0.5 s at 60 Hz)
    flop_period: int = 30  # ticks per 5-flop K cycle (the 3-flop's is timing_period)
    default_weight: float = 0.03  # constant-1 line -> 5-flop neuron 1 (the default mode)
    ball_weight: float = 0.2  # presence p -> 5-flop neuron 3 (the wave behaviour)
    position_gain: float = 0.3  # the 3-flop's drive is position_gain * (q @ W3)
    initiator_gene: bool = False  # an extension: ball_weight is a 193rd gene, evolved from
    # its value here (genome.py); SPEC's chromosome (False) has 192
    touch_gene: bool = False  # an extension: the summed touch readings drive 5-flop neuron 3
    # by touch_gain * (sum(s) - threshold), the threshold a gene evolved from touch_threshold
    touch_gain: float = 3.0  # drive per unit of summed readings
    touch_threshold: float = 3.65  # the starting threshold: a pinned ball reads 3.49-3.57 in
    # sum against a released, squeezed one's 3.73-3.85 (traces/low/train, beside straight)
    latch_weight: float = 0.0  # an extension: the 5-flop's latched state being the wave feeds
    # its neuron 3 with this weight, so a wave once started keeps on while the ball is there
    # (0: SPEC's wiring, no such input)

    def __post_init__(self) -> None:
        if self.timing_period < 2 or self.flop_period < 2:
            raise ValueError("timing_period and flop_period must be at least 2 ticks, got "
                             f"{self.timing_period} and {self.flop_period}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def differing(config: Any, other: Any) -> list[str]:
    """The names of the fields in which two instances of one config dataclass differ, in the
    class's order."""
    return [f.name for f in dataclasses.fields(config)
            if getattr(config, f.name) != getattr(other, f.name)]


def from_dict(cls: type[T], values: dict[str, Any]) -> T:
    """Build a config dataclass from a dict, refusing unknown keys (ValueError)."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} keys: {', '.join(unknown)}")
    return cls(**values)
