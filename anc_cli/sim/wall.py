"""The human's part: actions and how they drive the flexible wall (SPEC §2).

Per control tick the human gives ``move`` in {-1 toward the robot, 0, +1 away} and ``bend`` in
{-1 bulge down, 0, +1 bulge up}. ``move`` slides the wall's base along the floor at a fixed speed;
the foot, in a groove on the base, is pressed toward the robot with a constant force. ``bend``
grows a bulge toward the robot in place, then rolls it along the wall; with no bend key the
bulge relaxes and the wall stands straight. A bulge rolled off the top starts again, small, at
the bottom; rolled down, it stops at the bottom.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.waveform import bump


@dataclass(frozen=True)
class HumanAction:
    """One tick of the human's keys."""

    move: int = 0
    bend: int = 0

    def __post_init__(self) -> None:
        if self.move not in (-1, 0, 1) or self.bend not in (-1, 0, 1):
            raise ValueError(f"move and bend must be -1, 0 or 1, got {self.move}, {self.bend}")


IDLE = HumanAction()


@dataclass
class Bulge:
    """The wall's bulge: centre along the wall (joint units) and size in [0, 1]."""

    center: float
    size: float = 0.0

    def advance(self, bend: int, cfg: WorldConfig) -> None:
        """One control tick of the bend key: grow in place, then roll; relax with no key."""
        rate = cfg.control_dt / cfg.bulge_grow_s
        if bend == 0:
            self.size = max(0.0, self.size - rate)
            return
        if self.size < 1.0:
            self.size = min(1.0, self.size + rate)
            return
        lowest = lowest_center(cfg)
        self.center = max(lowest, self.center + bend * cfg.bulge_speed * cfg.control_dt
                          / cfg.segment_length)
        if self.center > cfg.wall_joints + cfg.bulge_joints / 2.0:  # rolled off the top
            self.center, self.size = lowest, 0.0

    def targets(self, cfg: WorldConfig) -> np.ndarray:
        """Wall joint targets in units of alpha, shape (wall_joints,)."""
        return self.size * bump(cfg.wall_joints, self.center, cfg.bulge_joints)


def lowest_center(cfg: WorldConfig) -> float:
    """The lowest bulge centre whose bump lies wholly on the wall (joint units)."""
    return cfg.bulge_joints / 2.0 - 0.5


def base_velocity(move: int, base_x: float, cfg: WorldConfig) -> float:
    """The base's velocity (m/s) for a move key; the base stops at the ends of its track."""
    velocity = move * cfg.wall_speed  # move -1 is toward the robot, at smaller x
    step = velocity * cfg.control_dt
    if base_x + step < cfg.wall_min_x or base_x + step > cfg.wall_max_x:
        return 0.0
    return velocity


def foot_force(foot_vx: float, base_vx: float, cfg: WorldConfig) -> float:
    """Horizontal force on the foot, N: a constant push toward the robot, damped."""
    return -cfg.foot_force - cfg.foot_damping * (foot_vx - base_vx)
