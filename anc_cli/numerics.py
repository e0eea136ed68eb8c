"""Arithmetic whose bits do not depend on the CPU, for every number a result is made of.

numpy hands a matrix product to BLAS, and OpenBLAS picks its kernel by the CPU it finds
(Haswell, SkylakeX, ...), each summing in its own order; numpy's float64 ``sin``, ``cos``,
``exp`` and ``log`` take their own vector loops on CPUs with AVX-512 and the C library's
elsewhere. So the same run gave other bits on another machine (the goldens, made on a machine
with AVX-512, failed on one without it) and a Dask cluster of mixed machines mixed them. Here:

- :func:`matmul` sums each output over the inner index in order, ``k = 0, 1, ...``, with one
  rounding per product and per sum: in C where the package was built with a compiler
  (``anc_cli/_numerics.c``), else in a numpy loop over k, the same bits (:data:`KERNEL`);
- :func:`sin`, :func:`cos`, :func:`exp`, :func:`log` are the C library's (``math``), element by
  element: on CPUs without AVX-512 the bits numpy gives, everywhere the same.
"""

from __future__ import annotations

import math

import numpy as np

try:  # built by setup.py where there is a C compiler (optional: the same bits without it)
    from anc_cli._numerics import matmul_into as _compiled_matmul
except ImportError:  # pragma: no cover - a build without a compiler
    _compiled_matmul = None

KERNEL = "Python" if _compiled_matmul is None else "C"  # where the products are summed


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for 1- or 2-d arrays, each output summed over k in order (CPU-independent)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim not in (1, 2) or b.ndim not in (1, 2):
        raise ValueError(f"matmul takes 1- or 2-d arrays, not {a.ndim}-d and {b.ndim}-d")
    left = np.ascontiguousarray(a.reshape(1, -1) if a.ndim == 1 else a)
    right = np.ascontiguousarray(b.reshape(-1, 1) if b.ndim == 1 else b)
    if left.shape[1] != right.shape[0] or left.shape[1] == 0:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not match")
    if _compiled_matmul is None:
        out = ordered_matmul(left, right)
    else:
        out = np.empty((left.shape[0], right.shape[1]))
        _compiled_matmul(left, right, out)
    shape = (*a.shape[:-1], *b.shape[1:])
    return out.reshape(shape)


def ordered_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for 2-d arrays, (m, k) and (k, n): the Python loop the C kernel is the twin of
    (each output ``a[i, 0] * b[0, j]``, then ``+ a[i, k] * b[k, j]`` for k = 1, 2, ...)."""
    out = a[:, 0, None] * b[0]
    for k in range(1, b.shape[0]):
        out = out + a[:, k, None] * b[k]
    return out


def _elementwise(function):
    def apply(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        values = np.fromiter(map(function, x.ravel()), dtype=float, count=x.size)
        if out is None:
            return values.reshape(x.shape)
        out[...] = values.reshape(x.shape)
        return out

    apply.__name__ = function.__name__
    apply.__doc__ = (f"The C library's {function.__name__} of each element (``out``: where to "
                     f"put them), the same bits on any CPU.")
    return apply


sin = _elementwise(math.sin)
cos = _elementwise(math.cos)
exp = _elementwise(math.exp)
log = _elementwise(math.log)
