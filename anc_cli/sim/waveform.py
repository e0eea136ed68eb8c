"""The bending bump shared by the human wall's bulge, the robot's wave baseline and the wave
generator's training target.

A bump of ``length`` L joints centred at ``center`` c (joint units: joint j sits at height
j * segment_length, segment k's middle at k + 1/2) is defined by the lean of each segment, in
units of the joint range alpha: a triangle wave over [c - L/2, c + L/2] that rises to +L/4
(toward the partner) at c - L/4, falls through 0 at c to -L/4 at c + L/4 and returns to 0 at
c + L/2. The joint targets are the differences of neighbouring leans, so each lies in [-1, 1]
(for L = 8: blocks of +alpha, -alpha, +alpha, a lean of up to 2 alpha = 30 degrees and a bulge
about one ball radius high), and they sum to zero whatever c is: the chain above a bump stands
straight. A bump reaching below joint 0 is cut there (keep c >= L/2 - 1/2 to avoid that);
one reaching past the top just runs off.
"""

from __future__ import annotations

import numpy as np


def lean(offset: np.ndarray, length: float) -> np.ndarray:
    """Segment lean in units of alpha at ``offset`` joints from a bump's centre."""
    quarter = length / 4.0
    x = np.asarray(offset, dtype=float)
    rising = np.minimum(x + 2.0 * quarter, -x)  # lower half: up to +quarter at -quarter
    falling = -np.minimum(x, 2.0 * quarter - x)  # upper half: down to -quarter at +quarter
    return np.where(np.abs(x) < 2.0 * quarter, np.where(x < 0.0, rising, falling), 0.0)


def bump(n_joints: int, center: float, length: float) -> np.ndarray:
    """Joint targets in [-1, 1] (units of alpha), shape (n_joints,), for a bump at ``center``:
    ``clip(diff(lean(arange(n) + 0.5 - center, length), prepend=0), -1, 1)``, the same doubles
    (a test holds them equal), worked one joint at a time in Python floats because the wall
    asks for a bump every tick its bulge moves, and a dozen numpy calls on 20 numbers cost
    several times these few float operations."""
    half = 2.0 * (length / 4.0)  # lean's 2 * quarter
    targets, below = [], 0.0  # the lean of the segment below joint j (0 under joint 0)
    for joint in range(n_joints):
        x = (joint + 0.5) - center
        if abs(x) < half:
            here = min(x + half, -x) if x < 0.0 else -min(x, half - x)
        else:
            here = 0.0
        step = here - below
        targets.append(-1.0 if step < -1.0 else 1.0 if step > 1.0 else step)
        below = here
    return np.array(targets)


def wave_center(position: int, length: float) -> float:
    """The bump centre (joint units) of wave position ``position``: its lowest joint is that one."""
    return position + length / 2.0 - 0.5


def targets_to_outputs(targets: np.ndarray) -> np.ndarray:
    """Joint targets in units of alpha -> muscle outputs u in (0, 1): u = (1 + target) / 2."""
    return 0.5 * (1.0 + np.asarray(targets, dtype=float))


def wave_table(n_joints: int, length: float) -> np.ndarray:
    """Muscle outputs u for every wave position, shape (n_joints positions, n_joints joints).

    Row p is the bump whose lowest joint is p: it enters at the floor (p = 0) and runs off the
    top (p near n_joints), one joint per position.
    """
    rows = [bump(n_joints, wave_center(p, length), length) for p in range(n_joints)]
    return targets_to_outputs(np.array(rows))
