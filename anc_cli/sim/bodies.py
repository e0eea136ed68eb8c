"""Building the robot universe in pymunk: arena, chains (robot and human wall), foot, ball.

Coordinates: x to the right, y up, metres. The robot stands at x = 0 and faces +x; the human's
wall stands to its right and faces -x. Joint angle convention (both chains): a positive angle
bends the segment above the joint toward the partner.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pymunk
import pymunk.batch
from pymunk._chipmunk_cffi import ffi as _ffi
from pymunk._chipmunk_cffi import lib as _chipmunk

from anc_cli.config import WorldConfig

try:  # built by setup.py where a C compiler was found (optional: the same bits without it)
    from anc_cli.sim._physics import poses_into as _compiled_poses
    from anc_cli.sim._physics import steps as _compiled_steps
except ImportError:  # pragma: no cover - a build without one: the Python loop, the same bits
    _compiled_steps = _compiled_poses = None
KERNEL = "Python" if _compiled_steps is None else "C"  # where a tick's chipmunk calls loop

FLOOR, SIDES, ROBOT, WALL, BALL = (1 << k for k in range(5))
EVERYTHING = 0xFFFFFFFF
ROBOT_GROUP, WALL_GROUP = 1, 2


# Chipmunk's own calls, which pymunk's Body.velocity, .position and .force make: the foot is
# read and pushed in every physics step, and the Vec2d, the tuple check and the property
# lookups around them were a twentieth of a tick (tests/test_world.py checks them against the
# properties)
_GET_VELOCITY, _SET_FORCE = _chipmunk.cpBodyGetVelocity, _chipmunk.cpBodySetForce
_GET_POSITION = _chipmunk.cpBodyGetPosition
# and GearJoint.phase's: a changed posture writes 16 phases, and pymunk's attribute hook and
# property around each made them 10.2 us, not 7.3 (tests/test_world.py checks them)
_SET_PHASE = _chipmunk.cpGearJointSetPhase
# and Space.step's: a tick is 12 steps, and pymunk's Python around each (the lock, the lists
# of things to add, remove and call back after a step, all empty in our worlds) cost some
# 4 us of the 40 a step takes
_STEP = _chipmunk.cpSpaceStep


@dataclass
class Chain:
    """A stack of capsule segments joined by pivots, each joint with a gear-joint muscle.

    ``facing`` is +1 when the chain's partner is to its right (+x), -1 when to its left.
    ``base`` is the body joint 0 hangs on (the static floor body, or the wall's foot).
    """

    base: pymunk.Body
    segments: list[pymunk.Body]
    pivots: list[pymunk.PivotJoint]
    muscles: list[pymunk.GearJoint]
    facing: int
    written: np.ndarray = field(init=False)  # the phases' bits as last written (0.0 at first)

    def __post_init__(self) -> None:
        self.written = np.zeros(len(self.muscles), dtype=np.int64)  # a new GearJoint's phase
        self._phases = [muscle._constraint for muscle in self.muscles]  # their cpConstraints

    def set_targets(self, targets_rad: np.ndarray) -> None:
        """Drive each joint toward its target relative angle (radians, positive toward partner).

        Only the phases that changed, to the bit, are written: a held posture changes none, and
        rewriting a phase with its own value does nothing (no body of ours ever sleeps)."""
        phases = -self.facing * np.asarray(targets_rad, dtype=float)
        bits = phases.view(np.int64)
        changed = np.flatnonzero(bits != self.written).tolist()
        if changed:
            values, handles = phases.tolist(), self._phases
            for joint in changed:  # self.muscles[joint].phase = values[joint]
                _SET_PHASE(handles[joint], values[joint])
            self.written = bits.copy()

    def joint_angles(self) -> np.ndarray:
        """Measured relative joint angles, radians, shape (n,), positive toward the partner."""
        lower = [self.base, *self.segments[:-1]]
        return np.array([-self.facing * (b.angle - a.angle)
                         for a, b in zip(lower, self.segments, strict=True)])

    def joint_velocities(self) -> np.ndarray:
        """Measured relative joint angular velocities, rad/s, shape (n,), as the angles."""
        lower = [self.base, *self.segments[:-1]]
        return np.array([-self.facing * (b.angular_velocity - a.angular_velocity)
                         for a, b in zip(lower, self.segments, strict=True)])

    def joint_separation(self) -> float:
        """Largest distance between the two anchors of any pivot, m."""
        return max((p.a.local_to_world(p.anchor_a) - p.b.local_to_world(p.anchor_b)).length
                   for p in self.pivots)


def new_space(cfg: WorldConfig) -> pymunk.Space:
    """An empty space with the solver settings of ``cfg``."""
    space = pymunk.Space()
    space.gravity = (0.0, -cfg.gravity)
    space.iterations = cfg.iterations
    space.collision_slop = cfg.collision_slop
    return space


def raw_stepper(space: pymunk.Space) -> Callable[[float], None]:
    """``space.step`` as chipmunk's own call: ``step(dt)`` advances ``space`` by dt seconds
    as ``space.step(dt)`` does, to the bit. For a space with no collision handlers or
    post-step callbacks, to which nothing is added or from which nothing is removed while it
    steps (ours: the ball's pin is removed between steps, where pymunk removes it at once).
    pymunk's checks of the bodies added since its last step (their masses) are made here,
    by its own step of 0 s, which chipmunk does not advance."""
    space.step(0.0)
    return partial(_STEP, space._space)  # the cpSpace pymunk steps (its owner: cffi)


TickStepper = Callable[[int, float, float, float, float], None]
"""``steps(count, dt, force, damping, base_vx)``: ``count`` physics steps of ``dt`` s, the
wall's foot pushed before each (:meth:`Foot.push_damped`)."""


def tick_stepper(space: pymunk.Space, foot: Foot) -> TickStepper | None:
    """A control tick's physics steps in one C call (``anc_cli/sim/_physics.c``): the chipmunk
    calls of ``count`` times ``foot.push_damped(force, damping, base_vx)`` then
    ``raw_stepper(space)(dt)``, the same calls in the same order (the same bits) without the
    Python around each; None where the package was built without a C compiler. ``space``
    must have been stepped once by :func:`raw_stepper` (pymunk's checks), and it and ``foot``
    must outlive the stepper (the C call holds their addresses, not them)."""
    if _compiled_steps is None:
        return None
    functions = (_ffi.addressof(_chipmunk, name) for name in
                 ("cpSpaceStep", "cpBodyGetVelocity", "cpBodySetForce"))
    return partial(_compiled_steps, *map(_address, functions), _address(space._space),
                   _address(foot.foot._body))


def _address(pointer) -> int:
    """A cffi pointer's address, as an int for the C calls."""
    return int(_ffi.cast("uintptr_t", pointer))


def add_arena(space: pymunk.Space, cfg: WorldConfig) -> None:
    """Floor at y = 0, two side walls and a ceiling, all static."""
    body, left, right, top = space.static_body, cfg.arena_left, cfg.arena_right, cfg.arena_height
    pieces = [((left, -0.01), (right, -0.01), FLOOR), ((left, 0.0), (left, top), SIDES),
              ((right, 0.0), (right, top), SIDES), ((left, top), (right, top), SIDES)]
    for a, b, category in pieces:
        shape = pymunk.Segment(body, a, b, 0.01)
        shape.friction = cfg.chain_friction
        shape.filter = pymunk.ShapeFilter(categories=category)
        space.add(shape)


def muscle_torque_limits(cfg: WorldConfig, n: int) -> np.ndarray:
    """Max torque per joint, N m, shape (n,): scale * sum_b m g (n - max(i, b))^2 h / 2.

    The static gravity load of the chain above joint i, summed over every bend point b, so the
    base joint holds the whole body and the top one only its own segment.
    """
    index = np.arange(n)
    load = (n - np.maximum.outer(index, index)) ** 2
    unit = cfg.segment_mass * cfg.gravity * cfg.segment_length / 2.0
    return cfg.muscle_torque_scale * unit * load.sum(axis=1)


def add_chain(space: pymunk.Space, cfg: WorldConfig, base: pymunk.Body, x: float, n: int,
              facing: int, category: int, group: int) -> Chain:
    """Stack ``n`` segments upward from the point (x, 0), joint 0 hanging on ``base``."""
    h, radius = cfg.segment_length, cfg.segment_width / 2.0
    half = h / 2.0  # capsule axis from joint to joint: neighbours' round ends overlap smoothly
    moment = pymunk.moment_for_segment(cfg.segment_mass, (0, -half), (0, half), radius)
    limits = muscle_torque_limits(cfg, n)
    segments, pivots, muscles = [], [], []
    below = base
    for i in range(n):
        body = pymunk.Body(cfg.segment_mass, moment * cfg.armature)
        body.position = (x, (i + 0.5) * h)
        shape = pymunk.Segment(body, (0, -half), (0, half), radius)
        shape.friction = cfg.chain_friction
        mask = EVERYTHING ^ FLOOR if i == 0 else EVERYTHING
        shape.filter = pymunk.ShapeFilter(group=group, categories=category, mask=mask)
        pivot = pymunk.PivotJoint(below, body, (x, i * h))
        pivot.collide_bodies = False
        muscle = pymunk.GearJoint(below, body, 0.0, 1.0)
        muscle.max_force = float(limits[i])
        muscle.error_bias = cfg.muscle_error_bias
        muscle.collide_bodies = False
        space.add(body, shape, pivot, muscle)
        segments.append(body)
        pivots.append(pivot)
        muscles.append(muscle)
        below = body
    return Chain(base=base, segments=segments, pivots=pivots, muscles=muscles, facing=facing)


def add_robot(space: pymunk.Space, cfg: WorldConfig) -> Chain:
    """The worm robot: ``cfg.n_joints`` segments on a floor pivot at x = 0, facing +x."""
    return add_chain(space, cfg, space.static_body, 0.0, cfg.n_joints, +1, ROBOT, ROBOT_GROUP)


@dataclass
class Foot:
    """The wall's foot: a kinematic base sliding on the floor and a foot in a groove on it."""

    base: pymunk.Body
    foot: pymunk.Body

    def compression(self, cfg: WorldConfig) -> float:
        """How far the foot has been pushed back from its groove's inner end, m (0 ... groove)."""
        return self.foot.position.x - (self.base.position.x - cfg.groove_length / 2.0)

    def __post_init__(self) -> None:
        self._handle, self._base = self.foot._body, self.base._body  # their cpBodies

    def base_x(self) -> float:
        """The base's x, m: ``base.position.x``."""
        return _GET_POSITION(self._base).x

    def velocity_x(self) -> float:
        """The foot's horizontal velocity, m/s: ``foot.velocity.x``."""
        return _GET_VELOCITY(self._handle).x

    def push_damped(self, force: float, damping: float, base_vx: float) -> None:
        """Set the foot's horizontal force for the next physics step (pymunk clears a body's
        force after every step) to ``force - damping * (velocity_x() - base_vx)`` N:
        ``foot.force = (sim.wall.foot_force(...), 0)``, whose constant is ``-force``, in one
        call (the world pushes before each of a tick's 12 steps)."""
        handle = self._handle
        _SET_FORCE(handle, (force - damping * (_GET_VELOCITY(handle).x - base_vx), 0.0))


class PoseReader:
    """The centre x, y (m) and angle (rad) of chosen bodies, read from pymunk in one batch call
    (``pymunk.batch``, or the C kernel) instead of three property reads a body: the same doubles."""

    FIELDS = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.ANGLE

    def __init__(self, space: pymunk.Space, bodies: list[pymunk.Body]) -> None:
        self._bodies = bodies  # alive as long as the reader: _handles holds their addresses
        self._handles = np.array([_address(body._body) for body in bodies], dtype=np.uint64)
        self._reads = (_address(_ffi.addressof(_chipmunk, "cpBodyGetPosition")),
                       _address(_ffi.addressof(_chipmunk, "cpBodyGetAngle")))
        self.space, self._buffer = space, pymunk.batch.Buffer()
        pymunk.batch.get_space_bodies(space, pymunk.batch.BodyFields.BODY_ID, self._buffer)
        order = list(memoryview(self._buffer.int_buf()).cast("P"))  # the space's body order
        self._count = len(order)
        layout = pymunk.batch.get_body_layout(self.FIELDS)
        x = layout[pymunk.batch.BodyFields.POSITION][0]
        angle = layout[pymunk.batch.BodyFields.ANGLE][0]
        rows = np.array([order.index(body.id) for body in bodies])[:, None]
        self._stride = layout.float_stride
        # where each chosen body's x, y and angle lie in the flat buffer, shape (bodies, 3)
        self._at = rows * self._stride + np.array([x, x + 1, angle])[None, :]

    def poses(self) -> np.ndarray:
        """Shape (len(bodies), 3): x, y, angle of each chosen body, in the order given: each
        body's two chipmunk reads in one C call (``anc_cli/sim/_physics.c``) where the package
        was built with a compiler, else :meth:`batched`."""
        if _compiled_poses is None:
            return self.batched()
        out = np.empty((len(self._handles), 3))
        _compiled_poses(*self._reads, self._handles, out)
        return out

    def batched(self) -> np.ndarray:
        """:meth:`poses` by pymunk's batch call (the same doubles)."""
        self._buffer.clear()
        pymunk.batch.get_space_bodies(self.space, self.FIELDS, self._buffer)
        records = np.frombuffer(self._buffer.float_buf(), dtype=float)
        if records.size != self._count * self._stride:
            raise RuntimeError("bodies were added to or removed from the space")
        return records[self._at]


def add_wall(space: pymunk.Space, cfg: WorldConfig) -> tuple[Chain, Foot]:
    """The human's flexible wall on its foot, at ``cfg.wall_start_x``, facing -x."""
    base = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    base.position = (cfg.wall_start_x, 0.0)
    foot = pymunk.Body(cfg.foot_mass, math.inf)
    groove = cfg.groove_length / 2.0
    foot.position = (cfg.wall_start_x - groove, 0.0)
    slide = pymunk.GrooveJoint(base, foot, (-groove, 0.0), (groove, 0.0), (0.0, 0.0))
    space.add(base, foot, slide)
    chain = add_chain(space, cfg, foot, foot.position.x, cfg.wall_joints, -1, WALL, WALL_GROUP)
    return chain, Foot(base=base, foot=foot)


def add_ball(space: pymunk.Space, cfg: WorldConfig, x: float, y: float) -> pymunk.Body:
    """The coconut: a dynamic circle at (x, y)."""
    moment = pymunk.moment_for_circle(cfg.ball_mass, 0.0, cfg.ball_radius)
    ball = pymunk.Body(cfg.ball_mass, moment)
    ball.position = (x, y)
    shape = pymunk.Circle(ball, cfg.ball_radius)
    shape.friction = cfg.ball_friction
    shape.filter = pymunk.ShapeFilter(categories=BALL)
    space.add(ball, shape)
    return ball


def hold(space: pymunk.Space, ball: pymunk.Body) -> pymunk.PivotJoint:
    """Pin the ball where it is until released (remove the returned joint to release it)."""
    pin = pymunk.PivotJoint(space.static_body, ball, tuple(ball.position))
    space.add(pin)
    return pin
