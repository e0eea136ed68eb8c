"""The robot's 48 touch sensors: 3 per segment on the side facing the wall (SPEC §2).

Sensor k of segment i sits on the segment's surface facing the partner, at 1/6, 1/2 and 5/6 of
its length from the bottom; index 3*i + k, so readings are ordered bottom to top. A reading is
``clip(1 - d / rho, 0, 1)``, d the distance from the sensor point to the ball's surface.
"""

from __future__ import annotations

import numpy as np

from anc_cli.config import WorldConfig

FRACTIONS = np.array([1.0 / 6.0, 0.5, 5.0 / 6.0])


def local_offsets(cfg: WorldConfig, facing: int) -> np.ndarray:
    """Sensor points in a segment's own frame, m, shape (3, 2)."""
    along = (FRACTIONS - 0.5) * cfg.segment_length
    across = np.full(3, facing * cfg.segment_width / 2.0)
    return np.stack([across, along], axis=1)


def sensor_points(poses: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """World positions of every sensor, m, shape (3n, 2), from segment poses (n, 3)."""
    x, y = _coordinates(poses, offsets)
    return np.stack([x, y], axis=2).reshape(-1, 2)


def _coordinates(poses: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sensors' x and y, m, each shape (n, 3): segment i's sensor k at [i, k]."""
    cos, sin = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    x = poses[:, None, 0] + cos[:, None] * offsets[None, :, 0] - sin[:, None] * offsets[None, :, 1]
    y = poses[:, None, 1] + sin[:, None] * offsets[None, :, 0] + cos[:, None] * offsets[None, :, 1]
    return x, y


def readings_of(poses: np.ndarray, offsets: np.ndarray, ball_xy: np.ndarray, ball_radius: float,
                sensor_range: float) -> np.ndarray:
    """Sensor readings in [0, 1], shape (3n,), of segments at ``poses`` (n, 3): 1 in contact, 0
    farther than ``sensor_range``. The points are :func:`sensor_points`', computed by the same
    operations but not stacked (two numpy calls fewer a tick)."""
    x, y = _coordinates(poses, offsets)
    gap = np.hypot(x.ravel() - ball_xy[0], y.ravel() - ball_xy[1]) - ball_radius
    return np.clip(1.0 - gap / sensor_range, 0.0, 1.0)
