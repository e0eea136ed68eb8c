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
from anc_cli.numerics import cos
from anc_cli.sim import game
from anc_cli.sim.bodies import (
    PoseReader,
    add_arena,
    add_ball,
    add_robot,
    add_wall,
    hold,
    new_space,
    raw_stepper,
    tick_stepper,
)
from anc_cli.sim.sensors import local_offsets, readings_of, sensor_points
from anc_cli.sim.wall import (
    IDLE,
    Bulge,
    HumanAction,
    base_velocity,
    lowest_center,
)


def default_ball_start(cfg: WorldConfig, height: float | None = None) -> tuple[float, float]:
    """Where the ball waits: just clear of the straight robot's face, at ``height`` (m)."""
    x = cfg.segment_width / 2.0 + cfg.ball_radius + 0.002
    return (x, cfg.release_height if height is None else height)


def unit_commands(commands: np.ndarray) -> np.ndarray:
    """``np.clip(np.nan_to_num(commands, nan=0.5), 0, 1)``: NaN read as 0.5, the rest clipped
    to [0, 1]. Commands already in [0, 1] (the controller's sigmoid outputs, a posture) are
    returned as they are, which is what the clip gives them, without numpy's two Python-level
    wrappers (14 of a changed posture's 17 us); a NaN fails both comparisons."""
    if commands.min() >= 0.0 and commands.max() <= 1.0:
        return commands
    return np.clip(np.nan_to_num(commands, nan=0.5), 0.0, 1.0)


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
        self._step = raw_stepper(self.space)  # space.step, to the bit, without pymunk's wrapper
        # and a tick's steps and pushes in one C call (None without the C kernel, or set to
        # None to take the Python loop: the same calls, the same bits)
        self._steps = tick_stepper(self.space, self.foot)
        self._sensor_offsets = local_offsets(cfg, self.robot.facing)
        # every chain segment and the ball, read in one batch call once a tick (_all_poses)
        self._reader = PoseReader(self.space, [*self.robot.segments, *self.wall.segments,
                                               self.ball])
        self._poses_tick, self._poses = -1, self._reader.poses()
        self._commanded: bytes | None = None  # the muscle commands whose targets are set
        self._bulge_set: tuple[float, float] | None = None  # the bulge whose targets are set
        self._base_vx: float | None = None  # the base velocity last set

    # ------------------------------------------------------------------ acting
    def release(self) -> None:
        """Let the ball go (no effect once released)."""
        if self._pin is not None:
            self.space.remove(self._pin)
            self._pin = None
            self.release_tick = self.tick

    def step(self, outputs: np.ndarray, action: HumanAction = IDLE) -> None:
        """Advance one control tick with muscle outputs ``outputs`` (n_joints,) in [0, 1].

        What did not change since the last tick is not written again (the same commands, the
        same bulge, the same base speed set the same values): the physics is the same, bit for
        bit, and a held posture costs no writes."""
        self._set_robot(outputs)
        self.bulge.advance(action.bend, self.cfg)
        self._set_wall()
        foot = self.foot
        base_vx = base_velocity(action.move, foot.base_x(), self.cfg)
        if base_vx != self._base_vx:
            foot.base.velocity = (base_vx, 0.0)
            self._base_vx = base_vx
        force, damping = -self.cfg.foot_force, self.cfg.foot_damping  # foot_force's terms
        if self._steps is not None:
            self._steps(self.cfg.substeps, self._dt, force, damping, base_vx)
        else:
            step, dt, push = self._step, self._dt, foot.push_damped
            for _ in range(self.cfg.substeps):
                push(force, damping, base_vx)  # foot_force(foot.velocity_x(), base_vx, cfg)
                step(dt)
        self.tick += 1
        if self.released and self.outcome is None:
            self.outcome = game.outcome(*self._judged_heights(), self.cfg)

    def _judged_heights(self) -> tuple[float, float]:
        """The ball's height and the robot's top, as the game judges them (game.outcome). While
        the ball's lowest point is not above the top segment's centre, which the robot's top
        never is below, that centre judges the ball as the top would (not out), and the top
        is not computed."""
        poses = self._all_poses()
        ball_y, top_centre = float(poses[-1, 1]), float(poses[self.cfg.n_joints - 1, 1])
        if ball_y - self.cfg.ball_radius <= top_centre:
            return ball_y, top_centre
        return ball_y, self.robot_top()

    def _set_robot(self, outputs: np.ndarray) -> None:
        """The muscles' targets alpha (2u - 1) from the commands u (NaN read as 0.5, clipped
        to [0, 1]), unless they are the last tick's to the bit."""
        commands = np.asarray(outputs, dtype=float)
        key = commands.tobytes()
        if key != self._commanded:
            self.robot.set_targets(self._alpha * (2.0 * unit_commands(commands) - 1.0))
            self._commanded = key

    def _set_wall(self) -> None:
        """The wall's targets from its bulge, unless the bulge is where and as big as it was."""
        shape = (self.bulge.center, self.bulge.size)
        if shape != self._bulge_set:
            self.wall.set_targets(self._alpha * self.bulge.targets(self.cfg))
            self._bulge_set = shape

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
        return self._all_poses()[-1, :2].copy()

    def ball_height(self) -> float:
        """Ball centre height, m."""
        return float(self._all_poses()[-1, 1])

    def ball_velocity(self) -> np.ndarray:
        """Ball velocity, m/s, shape (2,)."""
        return np.array(self.ball.velocity)

    def sensors(self) -> np.ndarray:
        """The robot's 3n touch readings in [0, 1], bottom to top."""
        poses = self._all_poses()
        return readings_of(poses[:self.cfg.n_joints], self._sensor_offsets, poses[-1, :2],
                           self.cfg.ball_radius, self.cfg.sensor_range)

    def sensor_points(self) -> np.ndarray:
        """World positions of the robot's sensors, m, shape (3n, 2)."""
        return sensor_points(self._robot_poses(), self._sensor_offsets)

    def _all_poses(self) -> np.ndarray:
        """Robot segments, wall segments and ball: x, y, angle, read from pymunk once a tick
        (sensors, the top, the ball and the recorder share them; nothing moves between two
        steps); :meth:`place_ball` reads them afresh."""
        if self._poses_tick != self.tick:
            self._poses = self._reader.poses()
            self._poses_tick = self.tick
        return self._poses

    def place_ball(self, centre: np.ndarray) -> None:
        """Put the ball's centre at ``centre`` (m) by hand, between two steps."""
        self.ball.position = (float(centre[0]), float(centre[1]))
        self._poses_tick = -1

    def _robot_poses(self) -> np.ndarray:
        return self._all_poses()[:self.cfg.n_joints]

    def robot_poses(self) -> np.ndarray:
        """Robot segment centres and angles, shape (n_joints, 3): x, y (m), angle (rad)."""
        return self._robot_poses().copy()

    def wall_poses(self) -> np.ndarray:
        """Wall segment centres and angles, shape (wall_joints, 3)."""
        return self._all_poses()[self.cfg.n_joints:-1].copy()

    def robot_top(self) -> float:
        """Height of the robot's top: the highest end of its segment axes, m."""
        poses = self._robot_poses()
        half = 0.5 * self.cfg.segment_length * np.abs(cos(poses[:, 2]))
        return float(np.max(poses[:, 1] + half))

    def joint_angles(self) -> np.ndarray:
        """Measured robot joint angles, rad, shape (n_joints,), positive toward the wall."""
        return self.robot.joint_angles()

    def joint_velocities(self) -> np.ndarray:
        """Measured robot joint angular velocities, rad/s, shape (n_joints,)."""
        return self.robot.joint_velocities()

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
