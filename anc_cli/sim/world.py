"""The robot universe of SPEC §2: build from a config, step one control tick, read it.

>>> world = World(WorldConfig())
>>> world.step(np.full(16, 0.5), HumanAction(move=-1))   # robot straight, wall moving in
>>> world.sensors().shape
(48,)

Each control tick runs ``cfg.substeps`` fixed physics steps. The ball is pinned at its start
point until :meth:`World.release`; from then on the game is ``won`` the moment its lowest point
rises above the top of the robot, and ``lost`` the moment it touches the floor. A world is never
copied or pickled: a replay builds a new one and starts from t = 0.
"""

from __future__ import annotations

import math

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim import game
from anc_cli.sim.bodies import add_arena, add_ball, add_robot, add_wall, hold, new_space
from anc_cli.sim.sensors import local_offsets, readings, sensor_points
from anc_cli.sim.wall import (
    IDLE,
    Bulge,
    HumanAction,
    base_velocity,
    foot_force,
    lowest_center,
)


def default_ball_start(cfg: WorldConfig, height: float | None = None) -> tuple[float, float]:
    """Where the ball waits: just clear of the straight robot's face, at ``height`` (m)."""
    x = cfg.segment_width / 2.0 + cfg.ball_radius + 0.002
    return (x, cfg.release_height if height is None else height)


class World:
    """One episode's physics. Actions: 16 muscle outputs u in (0, 1) and one HumanAction."""

    def __init__(self, cfg: WorldConfig | None = None,
                 ball_start: tuple[float, float] | None = None) -> None:
        self.cfg = cfg = cfg or WorldConfig()
        self.space = new_space(cfg)
        add_arena(self.space, cfg)
        self.robot = add_robot(self.space, cfg)
        self.wall, self.foot = add_wall(self.space, cfg)
        start = ball_start or default_ball_start(cfg)
        self.ball = add_ball(self.space, cfg, *start)
        self.ball_start = (float(start[0]), float(start[1]))
        self._pin = hold(self.space, self.ball)
        self.bulge = Bulge(center=lowest_center(cfg))
        self.tick = 0
        self.release_tick: int | None = None
        self.outcome: str | None = None
        self._alpha = math.radians(cfg.alpha_deg)
        self._dt = cfg.control_dt / cfg.substeps
        self._sensor_offsets = local_offsets(cfg, self.robot.facing)
        self._poses_tick, self._poses = -1, np.zeros((cfg.n_joints, 3))

    # ------------------------------------------------------------------ acting
    def release(self) -> None:
        """Let the ball go (no effect once released)."""
        if self._pin is not None:
            self.space.remove(self._pin)
            self._pin = None
            self.release_tick = self.tick

    def step(self, outputs: np.ndarray, action: HumanAction = IDLE) -> None:
        """Advance one control tick with muscle outputs ``outputs`` (n_joints,) in [0, 1]."""
        u = np.clip(np.nan_to_num(np.asarray(outputs, dtype=float), nan=0.5), 0.0, 1.0)
        self.robot.set_targets(self._alpha * (2.0 * u - 1.0))
        self.bulge.advance(action.bend, self.cfg)
        self.wall.set_targets(self._alpha * self.bulge.targets(self.cfg))
        base, foot = self.foot.base, self.foot.foot
        base_vx = base_velocity(action.move, base.position.x, self.cfg)
        base.velocity = (base_vx, 0.0)
        for _ in range(self.cfg.substeps):
            foot.force = (foot_force(foot.velocity.x, base_vx, self.cfg), 0.0)
            self.space.step(self._dt)
        self.tick += 1
        if self.released and self.outcome is None:
            self.outcome = game.outcome(self.ball.position.y, self.robot_top(), self.cfg)

    # ------------------------------------------------------------------ reading
    @property
    def time(self) -> float:
        """Simulated seconds since the start."""
        return self.tick * self.cfg.control_dt

    @property
    def released(self) -> bool:
        return self._pin is None

    @property
    def won(self) -> bool:
        return self.outcome == game.WON

    @property
    def lost(self) -> bool:
        return self.outcome == game.LOST

    def ball_position(self) -> np.ndarray:
        """Ball centre, m, shape (2,)."""
        return np.array(self.ball.position)

    def ball_velocity(self) -> np.ndarray:
        """Ball velocity, m/s, shape (2,)."""
        return np.array(self.ball.velocity)

    def sensors(self) -> np.ndarray:
        """The robot's 3n touch readings in [0, 1], bottom to top."""
        points = sensor_points(self._robot_poses(), self._sensor_offsets)
        return readings(points, self.ball_position(), self.cfg.ball_radius, self.cfg.sensor_range)

    def sensor_points(self) -> np.ndarray:
        """World positions of the robot's sensors, m, shape (3n, 2)."""
        return sensor_points(self._robot_poses(), self._sensor_offsets)

    def _robot_poses(self) -> np.ndarray:
        """The robot's poses, read from pymunk once per tick (sensors, top and recorder share
        them; nothing moves between two steps)."""
        if self._poses_tick != self.tick:
            self._poses = self.robot.poses()
            self._poses_tick = self.tick
        return self._poses

    def robot_poses(self) -> np.ndarray:
        """Robot segment centres and angles, shape (n_joints, 3): x, y (m), angle (rad)."""
        return self._robot_poses()

    def wall_poses(self) -> np.ndarray:
        """Wall segment centres and angles, shape (wall_joints, 3)."""
        return self.wall.poses()

    def robot_top(self) -> float:
        """Height of the robot's top: the highest end of its segment axes, m."""
        poses = self._robot_poses()
        half = 0.5 * self.cfg.segment_length * np.abs(np.cos(poses[:, 2]))
        return float(np.max(poses[:, 1] + half))

    def joint_angles(self) -> np.ndarray:
        """Measured robot joint angles, rad, shape (n_joints,), positive toward the wall."""
        return self.robot.joint_angles()

    def joint_separation(self) -> float:
        """Largest pivot anchor mismatch over both chains, m."""
        return max(self.robot.joint_separation(), self.wall.joint_separation())

    def wall_state(self) -> dict[str, float]:
        """Base and foot x (m), groove compression (m), bulge centre (joints) and size."""
        return {
            "base_x": self.foot.base.position.x,
            "foot_x": self.foot.foot.position.x,
            "compression": self.foot.compression(self.cfg),
            "bulge_center": self.bulge.center,
            "bulge_size": self.bulge.size,
        }
