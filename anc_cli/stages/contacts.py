"""Sensor patterns of the ball touching the robot, made in the simulated world (SPEC §4).

Two sources, both the real world's bodies and sensor model:

- *posed* contacts: the robot is driven into a posture (straight, a wave-table bump, or random
  joint targets) and simulated until it has settled under gravity and its muscles; then the
  ball is placed against its sensor side at random heights, pushed out of any segment it would
  overlap, and the 48 sensors are read. Each posture gives several placements.
- *episode* contacts: a scripted human (the ``low`` or ``high`` bot) plays a game beside the
  ``wave`` or ``straight`` baseline; every few ticks in which the ball touches the robot, the
  sensors are read. These include the squeeze of the human's wall and the ball rolling.

Both play through the world's one tick loop (:func:`anc_cli.sim.episode.run_episode`): a
posture settles as a game of an idle human beside a robot that holds its outputs. What a sample
holds is :class:`anc_cli.brain.contacts.Contacts`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from anc_cli.brain.contacts import ContactRecipe, Contacts, ContactSets
from anc_cli.config import WorldConfig
from anc_cli.numerics import cos, sin
from anc_cli.seeding import bot_stream
from anc_cli.sim.baselines import Straight, Wave
from anc_cli.sim.bots import BOTS
from anc_cli.sim.episode import run_episode
from anc_cli.sim.wall import IDLE, HumanAction
from anc_cli.sim.waveform import wave_table
from anc_cli.sim.world import World

POSTURES = ("straight", "wave", "random")
CONTROLLERS = {"wave": Wave, "straight": Straight}


def surface_gap(poses: np.ndarray, ball_xy: np.ndarray, cfg: WorldConfig) -> np.ndarray:
    """Distance from the ball's surface to each segment capsule's surface, m, shape (n,)."""
    half = 0.5 * cfg.segment_length
    axis = np.stack([-sin(poses[:, 2]), cos(poses[:, 2])], axis=1)
    rel = ball_xy[None, :] - poses[:, :2]
    along = np.clip(np.sum(rel * axis, axis=1), -half, half)
    nearest = poses[:, :2] + along[:, None] * axis
    distance = np.hypot(*(ball_xy[None, :] - nearest).T)
    return distance - cfg.ball_radius - 0.5 * cfg.segment_width


# ------------------------------------------------------------------ posed contacts
def posture_outputs(kind: str, cfg: WorldConfig, rng: np.random.Generator,
                    swing: float) -> np.ndarray:
    """Muscle outputs u (n_joints,) for a posture of ``kind``."""
    n = cfg.n_joints
    if kind == "straight":
        return np.full(n, 0.5)
    if kind == "wave":
        return wave_table(n, cfg.wave_joints)[rng.integers(n)]
    return 0.5 + rng.uniform(-swing, swing, size=n)


class Hold:
    """A robot that holds one posture: the same muscle outputs u every tick."""

    name = "hold"

    def __init__(self, outputs: np.ndarray) -> None:
        self.outputs = outputs

    def act(self, world: World) -> np.ndarray:
        return self.outputs


class Idle:
    """A human who presses nothing and never lets the ball go."""

    def act(self, world: World) -> tuple[HumanAction, bool]:
        return IDLE, False


def settled_world(outputs: np.ndarray, cfg: WorldConfig, settle_s: float) -> World:
    """A world whose robot has held ``outputs`` for ``settle_s`` (ball pinned out of reach)."""
    world = World(cfg, ball_start=(cfg.arena_left + 2.0 * cfg.ball_radius,
                                   cfg.arena_height - 2.0 * cfg.ball_radius))
    run_episode(world, Idle(), Hold(outputs), int(round(settle_s / cfg.control_dt)),
                stop_at_outcome=False)
    return world


def place_ball(world: World, height: float, gap: float) -> np.ndarray | None:
    """Put the ball against the robot's sensor side at ``height`` (m); its centre, or None.

    The ball starts ``gap`` off the segment at that height along its outward normal and is
    pushed further out until it overlaps no segment by more than the gap's lower bound.
    """
    cfg = world.cfg
    poses = world.robot_poses()
    x, y, angle = poses[int(np.argmin(np.abs(poses[:, 1] - height)))]
    half = 0.5 * cfg.segment_length
    along = np.clip(height - y, -half, half)
    normal = world.robot.facing * np.array([math.cos(angle), math.sin(angle)])
    axis = np.array([-math.sin(angle), math.cos(angle)])
    contact = np.array([x, y]) + along * axis + normal * 0.5 * cfg.segment_width
    centre = contact + normal * (cfg.ball_radius + gap)
    for _ in range(50):
        overlap = -np.min(surface_gap(poses, centre, cfg)) + min(gap, 0.0)
        if overlap <= 1e-6:
            return centre
        centre = centre + normal * overlap
    return None


def posed_contacts(cfg: WorldConfig, recipe: ContactRecipe, rng: np.random.Generator,
                   progress: Callable[[int, int], None] | None = None) -> Contacts:
    """``recipe.postures`` settled postures x ``recipe.placements`` ball placements each."""
    sensors, heights, gaps = [], [], []
    kinds = rng.choice(len(POSTURES), size=recipe.postures, p=recipe.posture_shares)
    for index, kind in enumerate(kinds):
        outputs = posture_outputs(POSTURES[kind], cfg, rng, recipe.random_swing)
        world = settled_world(outputs, cfg, recipe.settle_s)
        top = world.robot_top()
        for _ in range(recipe.placements):
            height = rng.uniform(0.0, top)
            centre = place_ball(world, height, rng.uniform(*recipe.gap_m))
            if centre is None or centre[1] < cfg.ball_radius + recipe.contact_gap_m:
                continue  # trapped in a fold, or the ball would be on the floor
            gap = float(np.min(surface_gap(world.robot_poses(), centre, cfg)))
            world.place_ball(centre)
            reading = world.sensors()
            if gap <= recipe.contact_gap_m and reading.max() > 0.0:
                sensors.append(reading)
                heights.append(centre[1])
                gaps.append(gap)
        if progress is not None:
            progress(index + 1, recipe.postures)
    count = len(sensors)
    return Contacts(np.array(sensors), np.array(heights), np.array(gaps),
                    np.full(count, "posed"))


# ------------------------------------------------------------------ episode contacts
def episode_contacts(cfg: WorldConfig, recipe: ContactRecipe, rng: np.random.Generator,
                     progress: Callable[[int, int], None] | None = None) -> Contacts:
    """Contacts sampled from ``recipe.episodes`` bot games beside the baselines."""
    sensors, heights, gaps = [], [], []
    for index in range(recipe.episodes):
        bot_name = ("low", "high")[index % 2]
        controller_name = ("wave", "straight")[(index // 2) % 2]
        bot = BOTS[bot_name](cfg, bot_stream(rng.integers(2**32)))
        world = World(cfg, bot.ball_start())
        controller = CONTROLLERS[controller_name](cfg)

        def collect(world: World, outputs: np.ndarray, action: HumanAction) -> None:
            if world.tick % recipe.every_ticks:
                return
            gap = float(np.min(surface_gap(world.robot_poses(), world.ball_position(), cfg)))
            if gap <= recipe.contact_gap_m:
                sensors.append(world.sensors())
                heights.append(world.ball.position.y)
                gaps.append(gap)

        ticks = int(round(recipe.episode_s / cfg.control_dt))
        run_episode(world, bot, controller, ticks, on_tick=collect)
        if progress is not None:
            progress(index + 1, recipe.episodes)
    count = len(sensors)
    return Contacts(np.array(sensors).reshape(count, cfg.n_sensors), np.array(heights),
                    np.array(gaps), np.full(count, "episode"))


def make_contact_sets(cfg: WorldConfig, recipe: ContactRecipe, held_out: ContactRecipe,
                      rng: np.random.Generator,
                      progress: Callable[[int, int], None] | None = None) -> ContactSets:
    """Posed and episode contacts for training, then fresh ones for the held-out test."""
    total = recipe.postures + recipe.episodes + held_out.postures + held_out.episodes
    done = 0

    def stage(offset: int) -> Callable[[int, int], None] | None:
        if progress is None:
            return None
        return lambda k, _n: progress(offset + k, total)

    parts = []
    for which in (recipe, held_out):
        posed = posed_contacts(cfg, which, rng, stage(done))
        done += which.postures
        games = episode_contacts(cfg, which, rng, stage(done))
        done += which.episodes
        parts.append(Contacts.join([posed, games]))
    return ContactSets(train=parts[0], held_out=parts[1])
