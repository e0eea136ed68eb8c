"""Limited-memory BFGS (Nocedal & Wright, *Numerical Optimization*, Algorithm 7.4/7.5) with a
backtracking Armijo line search, in numpy with no BLAS: the pretraining's optimiser.

scipy's L-BFGS-B takes its dot products from OpenBLAS, whose kernel (and so its order of
summation) depends on the CPU: the same pretraining gave other nets on another machine. Here
every dot product is one elementwise product and numpy's pairwise sum, so a net is trained to
the same bits on any CPU (:mod:`anc_cli.numerics`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Objective = Callable[[np.ndarray], tuple[float, np.ndarray]]  # x -> (f(x), gradient)

ARMIJO = 1e-4  # sufficient decrease: f(x + t d) <= f(x) + ARMIJO t g.d
SHRINK = (0.1, 0.5)  # a rejected step's next one, as a share of it: the quadratic's, clamped
SMALLEST_STEP = 1e-20
CURVATURE = 1e-10  # a pair (s, y) is kept when s.y > CURVATURE |s| |y| (keeps H positive)


@dataclass
class Minimum:
    """Where :func:`minimize` stopped: the point, its value, the iterations and why."""

    x: np.ndarray
    fun: float
    nit: int
    message: str


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` for vectors, as one product and numpy's pairwise sum (CPU-independent)."""
    return float(np.sum(a * b))


def minimize(objective: Objective, x0: np.ndarray, *, max_iterations: int, ftol: float,
             gtol: float, memory: int = 10,
             callback: Callable[[Minimum], None] | None = None) -> Minimum:
    """Minimise ``objective`` from ``x0``. Stops after ``max_iterations``, when the value's
    relative decrease ``(f_k - f_k+1) / max(|f_k|, |f_k+1|, 1)`` is at most ``ftol``, when the
    largest gradient component is at most ``gtol``, or when no step decreases the value.
    ``callback`` is called after every iteration."""
    x = np.array(x0, dtype=float)
    f, g = objective(x)
    pairs: deque[tuple[np.ndarray, np.ndarray, float]] = deque(maxlen=memory)
    for iteration in range(1, max_iterations + 1):
        if float(np.max(np.abs(g))) <= gtol:
            return Minimum(x, f, iteration - 1, "the gradient is below gtol")
        direction = -_inverse_hessian_times(g, pairs)
        slope = dot(g, direction)
        if slope >= 0.0:  # not a descent direction: forget the curvature, go downhill
            pairs.clear()
            direction, slope = -g, -dot(g, g)
        first = 1.0 if pairs else min(1.0, 1.0 / float(np.sum(np.abs(g))))
        found = _backtrack(objective, x, f, direction, slope, first)
        if found is None:
            return Minimum(x, f, iteration - 1, "no step along the search direction "
                                                "decreases the value")
        step, x_new, f_new, g_new = found
        s, y = x_new - x, g_new - g
        if dot(s, y) > CURVATURE * np.sqrt(dot(s, s) * dot(y, y)):
            pairs.append((s, y, 1.0 / dot(s, y)))
        decrease = (f - f_new) / max(abs(f), abs(f_new), 1.0)
        x, f, g = x_new, f_new, g_new
        if callback is not None:
            callback(Minimum(x, f, iteration, ""))
        if decrease <= ftol:
            return Minimum(x, f, iteration, "the relative decrease is below ftol")
    return Minimum(x, f, max_iterations, "the iteration limit was reached")


def _inverse_hessian_times(g: np.ndarray,
                           pairs: deque[tuple[np.ndarray, np.ndarray, float]]) -> np.ndarray:
    """The two-loop recursion: the L-BFGS inverse Hessian times ``g``."""
    q = g.copy()
    alphas = []
    for s, y, rho in reversed(pairs):
        alpha = rho * dot(s, q)
        q -= alpha * y
        alphas.append(alpha)
    if pairs:
        s, y, _ = pairs[-1]
        q *= dot(s, y) / dot(y, y)  # the initial Hessian's scale (N&W eq. 7.20)
    for (s, y, rho), alpha in zip(pairs, reversed(alphas), strict=True):
        beta = rho * dot(y, q)
        q += (alpha - beta) * s
    return q


def _backtrack(objective: Objective, x: np.ndarray, f: float, direction: np.ndarray,
               slope: float, step: float):
    """The first step from ``step`` down that decreases the value enough (Armijo), each
    rejected one replaced by the minimum of the quadratic through f, the slope and its value
    (clamped to :data:`SHRINK` of it); (step, x, f, g), or None below SMALLEST_STEP."""
    while step >= SMALLEST_STEP:
        x_new = x + step * direction
        f_new, g_new = objective(x_new)
        if np.isfinite(f_new) and f_new <= f + ARMIJO * step * slope:
            return step, x_new, f_new, g_new
        if np.isfinite(f_new):
            quadratic = -slope * step * step / (2.0 * (f_new - f - slope * step))
            step = min(max(quadratic, SHRINK[0] * step), SHRINK[1] * step)
        else:
            step *= SHRINK[0]
    return None
