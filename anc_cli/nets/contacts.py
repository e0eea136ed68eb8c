"""Sensor patterns of the ball touching the robot, made in the simulated world (SPEC §4).

Two sources, both the real world's bodies and sensor model:

- *posed* contacts: the robot is driven into a posture (straight, a wave-table bump, or random
  joint targets) and simulated until it has settled under gravity and its muscles; then the
  ball is placed against its sensor side at random heights, pushed out of any segment it would
  overlap, and the 48 sensors are read. Each posture gives several placements.
- *episode* contacts: a scripted human (the ``low`` or ``high`` bot) plays a game beside the
  ``wave`` or ``straight`` baseline; every few ticks in which the ball touches the robot, the
  sensors are read. These include the squeeze of the human's wall and the ball rolling.

Each sample carries the sensors (48,), the ball's height, its gap to the robot's surface, and
the height (in joint units) of the sensors' centre of mass: joint j sits at height j, so sensor
k of segment i is at i + (1/6, 1/2, 5/6)[k].
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from anc_cli.baselines import Straight, Wave
from anc_cli.bots import BOTS
from anc_cli.config import WorldConfig
from anc_cli.episode import run_episode
from anc_cli.waveform import wave_table
from anc_cli.world.human import HumanAction
from anc_cli.world.sensors import FRACTIONS
from anc_cli.world.world import World

POSTURES = ("straight", "wave", "random")
CONTROLLERS = {"wave": Wave, "straight": Straight}


@dataclass(frozen=True)
class ContactRecipe:
    """How many contacts of each source to make, and how."""

    postures: int = 120  # robot postures for posed contacts
    placements: int = 16  # ball placements per posture
    posture_shares: tuple[float, float, float] = (0.2, 0.4, 0.4)  # straight, wave, random
    random_swing: float = 0.3  # random postures: u uniform in 0.5 +- this
    settle_s: float = 1.0  # simulated time for a posture to settle
    gap_m: tuple[float, float] = (-0.0005, 0.002)  # ball surface to robot surface
    episodes: int = 6  # bot games for episode contacts
    episode_s: float = 25.0  # longest game
    every_ticks: int = 6  # sample one contact tick in this many
    contact_gap_m: float = 0.002  # a tick counts as a contact when the gap is at most this

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class Contacts:
    """Contact samples: sensors (N, 48), ball height (N,) m, gap (N,) m, source (N,) str."""

    sensors: np.ndarray
    ball_height: np.ndarray
    gap: np.ndarray
    source: np.ndarray

    def __len__(self) -> int:
        return len(self.sensors)

    def centre_of_mass(self) -> np.ndarray:
        """Height of the sensors' centre of mass, joint units, shape (N,)."""
        return sensor_centre_of_mass(self.sensors)

    @classmethod
    def join(cls, parts: list[Contacts]) -> Contacts:
        return cls(*(np.concatenate([getattr(p, f.name) for p in parts])
                     for f in dataclasses.fields(cls)))


def sensor_heights(n_sensors: int) -> np.ndarray:
    """Each sensor's height in joint units, shape (n_sensors,)."""
    return np.repeat(np.arange(n_sensors // 3), 3) + np.tile(FRACTIONS, n_sensors // 3)


def sensor_centre_of_mass(sensors: np.ndarray) -> np.ndarray:
    """Reading-weighted mean sensor height, joint units, shape (N,) (NaN where all are 0)."""
    heights = sensor_heights(sensors.shape[-1])
    total = sensors.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (sensors @ heights) / total


def surface_gap(poses: np.ndarray, ball_xy: np.ndarray, cfg: WorldConfig) -> np.ndarray:
    """Distance from the ball's surface to each segment capsule's surface, m, shape (n,)."""
    half = 0.5 * cfg.segment_length
    axis = np.stack([-np.sin(poses[:, 2]), np.cos(poses[:, 2])], axis=1)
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


def settled_world(outputs: np.ndarray, cfg: WorldConfig, settle_s: float) -> World:
    """A world whose robot has held ``outputs`` for ``settle_s`` (ball pinned out of reach)."""
    world = World(cfg, ball_start=(cfg.arena_left + 2.0 * cfg.ball_radius,
                                   cfg.arena_height - 2.0 * cfg.ball_radius))
    for _ in range(int(round(settle_s / cfg.control_dt))):
        world.step(outputs)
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
    normal = world.robot.facing * np.array([np.cos(angle), np.sin(angle)])
    axis = np.array([-np.sin(angle), np.cos(angle)])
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
            world.ball.position = tuple(centre)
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
        bot = BOTS[bot_name](cfg, np.random.default_rng(rng.integers(2**32)))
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


@dataclass
class ContactSets:
    """Training and held-out contacts; held-out ones come from postures and games not trained on."""

    train: Contacts
    held_out: Contacts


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
