"""The robot's 48 touch sensors: 3 per segment on the side facing the wall (SPEC §2).

Sensor k of segment i sits on the segment's surface facing the partner, at 1/6, 1/2 and 5/6 of
its length from the bottom; index 3*i + k, so readings are ordered bottom to top. A reading is
``clip(1 - d / rho, 0, 1)``, d the distance from the sensor point to the ball's surface.
"""

from __future__ import annotations

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.numerics import cos, sin

try:  # built by setup.py where a C compiler was found (optional: the same bits without it)
    from anc_cli.sim._sensors import readings_into as _compiled_readings
except ImportError:  # pragma: no cover - a build without one: numpy's calls, the same bits
    _compiled_readings = None
KERNEL = "Python" if _compiled_readings is None else "C"  # where the readings are worked

FRACTIONS = np.array([1.0 / 6.0, 0.5, 5.0 / 6.0])


def local_offsets(cfg: WorldConfig, facing: int) -> np.ndarray:
    """Sensor points in a segment's own frame, m, shape (3, 2)."""
    along = (FRACTIONS - 0.5) * cfg.segment_length
    across = np.full(3, facing * cfg.segment_width / 2.0)
    return np.stack([across, along], axis=1)


def sensor_points(poses: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """World positions of every sensor, m, shape (3n, 2), from segment poses (n, 3)."""
    return _points(poses, offsets).transpose(1, 2, 0).reshape(-1, 2)


def _points(poses: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The sensors' x and y, m, shape (2, n, 3): segment i's sensor k at [:, i, k].

    ``x = (px + cos * across) - sin * along`` and ``y = (py + sin * across) + cos * along``,
    worked as one array: ``(-sin) * along`` added is ``sin * along`` taken off, to the bit
    (``-(s * l)`` is ``(-s) * l``, and ``a - b`` is ``a + (-b)``); ``across`` is one number,
    the same for a segment's three sensors. Fewer numpy calls than x and y apart."""
    across, along, angle = float(offsets[0, 0]), offsets[:, 1], poses[:, 2]
    trig = np.empty((3, len(angle)))  # rows: -sin, cos, sin
    sin(angle, out=trig[2])
    cos(angle, out=trig[1])
    np.negative(trig[2], out=trig[0])
    centre = trig[1:3] * across  # (2, n): cos * across, sin * across
    centre += poses[:, :2].T  # + (px, py)
    points = trig[0:2, :, None] * along  # (2, n, 3): -sin * along, cos * along
    points += centre[:, :, None]
    return points


def readings_of(poses: np.ndarray, offsets: np.ndarray, ball_xy: np.ndarray, ball_radius: float,
                sensor_range: float) -> np.ndarray:
    """Sensor readings in [0, 1], shape (3n,), of segments at ``poses`` (n, 3): 1 in contact, 0
    farther than ``sensor_range``: :func:`sensor_points`' points, the rest worked in place
    (the same doubles as ``clip(1 - (hypot(x - bx, y - by) - r) / range, 0, 1)``). In C
    where the package was built with a compiler (``anc_cli/sim/_sensors.c``, the same
    operations in the same order: the same bits; numpy's twenty calls were a tenth of a tick),
    else :func:`readings_python`."""
    if _compiled_readings is not None and poses.flags.c_contiguous and poses.dtype == float:
        out = np.empty(len(offsets) * len(poses))
        _compiled_readings(poses, offsets, float(ball_xy[0]), float(ball_xy[1]), ball_radius,
                           sensor_range, out)
        return out
    return readings_python(poses, offsets, ball_xy, ball_radius, sensor_range)


def readings_python(poses: np.ndarray, offsets: np.ndarray, ball_xy: np.ndarray,
                    ball_radius: float, sensor_range: float) -> np.ndarray:
    """:func:`readings_of` by numpy's calls (what ``_sensors.c`` does in C, the same bits)."""
    points = _points(poses, offsets)
    points -= ball_xy[:, None, None]
    reading = np.hypot(points[0], points[1])
    reading -= ball_radius
    reading /= sensor_range
    np.subtract(1.0, reading, out=reading)
    np.maximum(reading, 0.0, out=reading)  # clip's own two comparisons, without its wrapper
    return np.minimum(reading, 1.0, out=reading).ravel()
