"""World contacts as the sensor nets learn them (SPEC §4): what a sample holds and how many.

A sample is the 48 sensors (3 per segment, bottom to top) read with the ball touching the
robot, the ball's height, its gap to the robot's surface and where it came from (``posed`` or
``episode``). The height of the sensors' centre of mass is in joint units: joint j sits at height
j, so sensor k of segment i is at i + (1/6, 1/2, 5/6)[k]. The contacts are made in the world by
:mod:`anc_cli.stages.contacts`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from anc_cli.numerics import matmul
from anc_cli.sim.sensors import FRACTIONS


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
        return matmul(sensors, heights) / total


@dataclass
class ContactSets:
    """Training and held-out contacts; held-out ones come from postures and games not trained on."""

    train: Contacts
    held_out: Contacts
