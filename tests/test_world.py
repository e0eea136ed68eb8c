"""Physical checks of the robot universe, each measured in the real pymunk world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anc_cli.config import WorldConfig
from anc_cli.sim.wall import HumanAction, foot_force
from anc_cli.sim.waveform import bump, lean, wave_table
from anc_cli.sim.world import World

CFG = WorldConfig()
AWAY = (1.2, 3.0)  # a pinned ball far from both bodies
ALPHA = math.radians(CFG.alpha_deg)


def straight(cfg=CFG):
    return np.full(cfg.n_joints, 0.5)


def top_xy(world):
    return world.robot_poses()[-1, :2]


def test_robot_stands_upright_for_a_minute():
    world = World(CFG, AWAY)
    start = top_xy(world)
    drift = 0.0
    for _ in range(3600):
        world.step(straight())
        drift = max(drift, np.linalg.norm(top_xy(world) - start))
    assert drift < 0.02


def test_robot_recovers_from_a_push_within_3_s():
    world = World(CFG, AWAY)
    start = top_xy(world)
    world.robot.segments[-1].apply_impulse_at_local_point((1.0, 0.0))
    deviations = []
    for _ in range(180):
        world.step(straight())
        deviations.append(np.linalg.norm(top_xy(world) - start))
    assert max(deviations) > 0.02  # the push did move the top
    assert deviations[-1] < 0.005  # ... and 3 s later it stands again


def test_muscles_track_steps_of_two_alpha():
    """Zig-zag joint targets flipped between +alpha and -alpha: error after 1 s and 2 s."""
    world = World(CFG, AWAY)
    zigzag = np.resize([1.0, -1.0], CFG.n_joints)
    errors = {}
    for tick in range(240):
        sign = 1.0 if tick < 120 else -1.0
        world.step(0.5 + 0.5 * sign * zigzag)
        if tick in (179, 239):
            errors[tick] = np.degrees(np.abs(world.joint_angles() - sign * ALPHA * zigzag)).max()
    assert errors[179] < 2.0
    assert errors[239] < 0.2


def test_muscles_follow_the_travelling_wave():
    world = World(CFG, AWAY)
    table = wave_table(CFG.n_joints, CFG.wave_joints)
    commanded, measured = [], []
    for tick in range(2 * CFG.n_joints * 30):
        outputs = table[tick // 30 % CFG.n_joints]
        world.step(outputs)
        commanded.append(ALPHA * (2 * outputs - 1))
        measured.append(world.joint_angles())
    error = np.degrees(np.abs(np.array(commanded) - np.array(measured)))
    assert error.mean() < 4.0  # measured 2.8 degrees (lag ~0.33 s at each wave step)


def test_free_ball_falls_with_g():
    world = World(CFG, AWAY)
    world.release()
    heights = []
    for _ in range(30):
        world.step(straight())
        heights.append(world.ball_position()[1])
    t = np.arange(1, 31) * CFG.control_dt
    g = -2.0 * np.polyfit(t, heights, 2)[0]
    assert g == pytest.approx(CFG.gravity, rel=0.01)


def test_random_commands_for_ten_minutes_stay_sound():
    rng = np.random.default_rng(5)
    world = World(CFG)
    world.release()
    left, right, top = CFG.arena_left, CFG.arena_right, CFG.arena_height
    worst_separation = 0.0
    for tick in range(10 * 60 * 60):
        if tick % 30 == 0:
            outputs = rng.uniform(0.0, 1.0, CFG.n_joints)
            action = HumanAction(int(rng.integers(-1, 2)), int(rng.integers(-1, 2)))
        world.step(outputs, action)
        if tick % 10 == 0:
            bodies = np.vstack([world.robot_poses()[:, :2], world.wall_poses()[:, :2],
                                world.ball_position()[None, :]])
            assert np.isfinite(bodies).all()
            assert (bodies[:, 0] > left).all() and (bodies[:, 0] < right).all()
            assert (bodies[:, 1] > -0.05).all() and (bodies[:, 1] < top).all()
            worst_separation = max(worst_separation, world.joint_separation())
    assert worst_separation < 0.001


def test_sensors_read_zero_with_the_ball_away():
    world = World(CFG, AWAY)
    world.step(straight())
    assert world.sensors().shape == (CFG.n_sensors,)
    assert not world.sensors().any()


@pytest.mark.parametrize("height", [0.33, 0.9, 1.41])
def test_sensors_at_contact_are_local_and_ordered_bottom_to_top(height):
    x = CFG.segment_width / 2 + CFG.ball_radius  # touching the straight robot's face
    world = World(CFG, (x, height))
    readings = world.sensors()
    points = world.sensor_points()
    assert np.all(np.diff(points[:, 1]) > 0)  # bottom to top
    nearest = int(np.argmin(np.abs(points[:, 1] - height)))
    assert readings[nearest] >= 0.9
    gap = np.hypot(points[:, 0] - x, points[:, 1] - height) - CFG.ball_radius
    assert (readings[gap > CFG.sensor_range] == 0).all()
    assert (readings[gap <= 0.5 * CFG.sensor_range] > 0).all()


@pytest.mark.parametrize("n", [3, 8])
def test_other_body_lengths_stand(n):
    cfg = WorldConfig(n_joints=n)
    world = World(cfg, AWAY)
    for _ in range(300):
        world.step(straight(cfg))
    assert world.sensors().shape == (3 * n,)
    assert world.robot_top() == pytest.approx(n * cfg.segment_length, abs=0.005)


def test_bump_targets_sum_to_zero_so_the_chain_above_stands_straight():
    for center in np.linspace(3.5, CFG.n_joints - CFG.wave_joints / 2 - 0.5, 23):  # wholly on
        targets = bump(CFG.n_joints, center, CFG.wave_joints)
        assert np.abs(targets).max() <= 1.0
        assert abs(targets.sum()) < 1e-12


def test_bump_is_the_clipped_differences_of_its_leans_to_the_bit():
    # bump works joint by joint in Python floats for speed; its definition is lean's numpy
    # form, and the golden wave weights and every recorded game were made with that form
    rng = np.random.default_rng(7)
    centres = np.concatenate([rng.uniform(-4.0, 26.0, 3000), np.arange(-32, 208) / 8.0])
    for n, length in ((CFG.n_joints, CFG.wave_joints), (CFG.wall_joints, CFG.bulge_joints),
                      (16, 6.0), (20, 5.0)):
        for center in centres:
            leans = lean(np.arange(n) + 0.5 - center, length)
            defined = np.clip(np.diff(leans, prepend=0.0), -1.0, 1.0)
            assert bump(n, float(center), length).tobytes() == defined.tobytes(), (n, center)


def test_ball_is_held_until_released():
    world = World(CFG, AWAY)
    for _ in range(60):
        world.step(straight())
    assert world.ball_position() == pytest.approx(AWAY)
    assert not world.released and world.outcome is None


def test_dropped_ball_loses():
    world = World(CFG, (0.8, 0.5))
    world.release()
    while world.outcome is None and world.tick < 120:
        world.step(straight())
    assert world.lost


def test_the_foot_is_read_and_pushed_as_its_properties_would():
    """Foot.velocity_x and Foot.push_damped call chipmunk directly: the same doubles as
    pymunk's ``foot.velocity.x`` and ``foot.force = (foot_force(...), 0)``, in a game where the
    foot moves."""
    cfg = WorldConfig()
    world = World(cfg)
    for tick in range(40):
        base_vx = -cfg.wall_speed if tick < 20 else cfg.wall_speed
        world.step(np.full(16, 0.5), HumanAction(move=-1 if tick < 20 else 1))
        foot = world.foot
        assert foot.velocity_x() == foot.foot.velocity.x
        assert foot.base_x() == foot.base.position.x
        assert world.ball_height() == world.ball_position()[1]
        foot.push_damped(-cfg.foot_force, cfg.foot_damping, base_vx)
        expected = foot_force(foot.foot.velocity.x, base_vx, cfg)
        assert tuple(foot.foot.force) == (expected, 0.0)
    assert world.foot.velocity_x() != 0.0


def test_the_muscles_phases_are_written_as_their_property_would():
    """Chain.set_targets writes each changed phase through chipmunk: GearJoint.phase reads back
    the doubles asked for, on both chains, over postures that change some joints and not
    others."""
    world, draw = World(WorldConfig()), np.random.default_rng(3)
    for _ in range(30):
        for chain in (world.robot, world.wall):
            targets = draw.uniform(-0.3, 0.3, len(chain.muscles))
            targets[::3] = 0.1  # these joints keep their phase from tick to tick
            chain.set_targets(targets)
            phases = [muscle.phase for muscle in chain.muscles]
            assert phases == (-chain.facing * targets).tolist()
        world.step(np.full(16, 0.5))


def test_readings_worked_in_place_are_the_plain_formulas_doubles():
    """sensor_points against the plain rotation, px + cos * across - sin * along (and y
    alike), and readings_of against clip(1 - (hypot(x - bx, y - by) - r) / range, 0, 1) on
    those points, for 2,000 random postures and balls and a robot facing either way, compared
    with ==."""
    from anc_cli.sim.sensors import local_offsets, readings_of, sensor_points

    draw = np.random.default_rng(8)
    for case in range(2000):
        offsets = local_offsets(CFG, (+1, -1)[case % 2])
        poses = np.column_stack([draw.normal(0.0, 0.05, 16), draw.uniform(0.0, 0.8, 16),
                                 draw.normal(0.0, 0.5, 16)])
        ball = np.array([draw.normal(0.05, 0.05), draw.uniform(0.0, 0.8)])
        cos, sin = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        across, along = offsets[:, 0], offsets[:, 1]
        x = poses[:, 0:1] + cos * across - sin * along
        y = poses[:, 1:2] + sin * across + cos * along
        points = np.stack([x, y], axis=2).reshape(-1, 2)
        assert sensor_points(poses, offsets).tobytes() == points.tobytes(), case
        gap = np.hypot(points[:, 0] - ball[0], points[:, 1] - ball[1]) - CFG.ball_radius
        plain = np.clip(1.0 - gap / CFG.sensor_range, 0.0, 1.0)
        got = readings_of(poses, offsets, ball, CFG.ball_radius, CFG.sensor_range)
        assert got.tobytes() == plain.tobytes(), case


def test_commands_in_range_skip_the_clip_and_give_its_targets():
    """unit_commands against np.clip(np.nan_to_num(u, nan=0.5), 0, 1), through the targets
    alpha (2u - 1) the world sets, compared with ==: 30,000 command vectors in [0, 1] and
    beyond, with NaN, infinities and signed zeros among them."""
    from anc_cli.sim.world import unit_commands

    alpha, draw = math.radians(CFG.alpha_deg), np.random.default_rng(12)
    specials = [np.nan, np.inf, -np.inf, -0.0, 0.0, 1.0, 1.0 + 1e-12, -1e-300]
    for case in range(30000):
        u = draw.uniform(0.0, 1.0, 16) if case % 3 else draw.normal(0.5, 1.0, 16)
        if case % 5 == 0:
            u[draw.integers(0, 16, 3)] = draw.choice(specials, 3)
        clipped = np.clip(np.nan_to_num(u, nan=0.5), 0.0, 1.0)
        assert (alpha * (2.0 * unit_commands(u) - 1.0)).tobytes() == \
            (alpha * (2.0 * clipped - 1.0)).tobytes(), case


def test_the_c_readings_give_numpys_bits():
    """The touch readings in C (``_sensors.c``) against numpy's calls, compared with ==:
    3,000 random postures (angles up to hundreds of radians) and balls, either facing, a NaN
    pose among them (NaN stays NaN through the clip, as numpy's keeps it)."""
    from anc_cli.sim import sensors

    assert sensors.KERNEL == "C"  # built here by make install
    draw = np.random.default_rng(9)
    for case in range(3000):
        offsets = sensors.local_offsets(CFG, (+1, -1)[case % 2])
        poses = np.column_stack([draw.normal(0.0, 0.1, 16), draw.uniform(0.0, 1.6, 16),
                                 draw.normal(0.0, float(draw.choice([0.3, 3.0, 300.0])), 16)])
        if case % 100 == 0:
            poses[3, 2] = np.nan
        ball = np.array([draw.normal(0.1, 0.1), draw.uniform(0.0, 1.6)])
        got = sensors.readings_of(poses, offsets, ball, CFG.ball_radius, CFG.sensor_range)
        numpy_s = sensors.readings_python(poses, offsets, ball, CFG.ball_radius,
                                          CFG.sensor_range)
        assert got.tobytes() == numpy_s.tobytes(), case


def test_a_game_stepped_in_c_is_the_python_loops_game():
    """A tick's steps and pushes in one C call (``_physics.c``), and the poses read by it,
    against the Python loop of chipmunk calls and pymunk's batch read: two worlds given the
    same random commands and keys for 8 s (the ball released, the wall moving and bending)
    stay the same to the bit, every body, every tick."""
    from anc_cli.sim import bodies

    assert bodies.KERNEL == "C"  # built here by make install
    worlds, draw = (World(CFG), World(CFG)), np.random.default_rng(10)
    worlds[1]._steps = None  # the Python loop
    for tick in range(round(8.0 / CFG.control_dt)):
        if tick == 30:
            for world in worlds:
                world.release()
        commands = draw.random(16) if tick % 7 else straight()
        action = HumanAction(move=int(draw.integers(-1, 2)), bend=int(draw.integers(-1, 2)))
        for world in worlds:
            world.step(commands, action)
        c_loop, python_loop = worlds
        assert c_loop._reader.poses().tobytes() == python_loop._reader.batched().tobytes()
        assert c_loop._reader.poses().tobytes() == python_loop._reader.poses().tobytes()
        assert c_loop.foot.velocity_x() == python_loop.foot.velocity_x()
        assert c_loop.outcome == python_loop.outcome
    assert c_loop.foot.velocity_x() != 0.0 and c_loop.ball_height() != CFG.release_height
