"""The same bits on any CPU (:mod:`anc_cli.numerics`, :mod:`anc_cli.brain.lbfgs`): products
summed in order, the C library's sin, cos, exp and log, an optimiser with no BLAS; and a net
pretrained in a process whose numpy may use none of its CPU-specific loops is the same net."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from anc_cli import numerics
from anc_cli.brain import lbfgs
from anc_cli.store.format import read_artefact


def ordered_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` written out: each output summed over k = 0, 1, ... (the rule matmul keeps)."""
    a2, b2 = np.atleast_2d(a), b.reshape(b.shape[0], -1)
    out = np.empty((a2.shape[0], b2.shape[1]))
    for i in range(a2.shape[0]):
        for j in range(b2.shape[1]):
            total = a2[i, 0] * b2[0, j]
            for k in range(1, a2.shape[1]):
                total = total + a2[i, k] * b2[k, j]
            out[i, j] = total
    return out.reshape(np.broadcast_shapes((a @ b).shape))


@pytest.mark.parametrize(("left", "right"), [((48,), (48, 24)), ((20, 48), (48, 16)),
                                             ((7, 16), (16,)), ((19,), (19,)), ((3, 1), (1, 5)),
                                             ((300, 48), (48, 1))])
def test_a_product_sums_each_output_in_order(left, right):
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=left), rng.normal(size=right)
    got = numerics.matmul(a, b)
    assert got.shape == (a @ b).shape
    assert np.array_equal(got, ordered_product(a, b))
    a2, b2 = np.atleast_2d(a), b.reshape(b.shape[0], -1)
    assert np.array_equal(numerics.ordered_matmul(a2, b2).reshape(got.shape), got)


def test_the_c_products_are_the_python_loops_on_random_cases():
    rng = np.random.default_rng(8)
    for _ in range(300):
        m, k, n = rng.integers(1, 40, size=3)
        a = rng.normal(size=(m, k)) * 10.0 ** rng.integers(-8, 8)
        b = rng.normal(size=(k, n)) * 10.0 ** rng.integers(-8, 8)
        assert np.array_equal(numerics.matmul(a, b), numerics.ordered_matmul(a, b))
    transposed = rng.normal(size=(9, 4)).T  # not C-contiguous: copied, the same sums
    assert np.array_equal(numerics.matmul(transposed, np.eye(9)), transposed)


def test_impossible_products_are_refused():
    with pytest.raises(ValueError, match="1- or 2-d"):
        numerics.matmul(np.ones((2, 2, 2)), np.ones((2, 2)))
    with pytest.raises(ValueError, match="do not match"):
        numerics.matmul(np.ones((2, 3)), np.ones((2, 2)))


@pytest.mark.parametrize("name", ["sin", "cos", "exp", "log"])
def test_the_elementary_functions_are_the_c_librarys(name):
    x = np.abs(np.random.default_rng(6).normal(size=(40, 3)) * 4) + 1e-3
    got = getattr(numerics, name)(x)
    assert got.shape == x.shape
    assert np.array_equal(got, np.vectorize(getattr(math, name))(x))
    out = np.empty_like(x)
    assert getattr(numerics, name)(x, out=out) is out and np.array_equal(out, got)


def test_lbfgs_finds_the_minimum_of_a_quadratic_and_of_rosenbrocks_valley():
    scale = np.arange(1.0, 21.0)

    def quadratic(x):
        return float(0.5 * np.sum(scale * (x - 1.0) ** 2)), scale * (x - 1.0)

    found = lbfgs.minimize(quadratic, np.zeros(20), max_iterations=200, ftol=0.0, gtol=1e-10)
    assert np.max(np.abs(found.x - 1.0)) < 1e-9 and found.message == "the gradient is below gtol"

    def rosenbrock(x):
        f = 100.0 * (x[1] - x[0] ** 2) ** 2 + (1.0 - x[0]) ** 2
        g = np.array([-400.0 * x[0] * (x[1] - x[0] ** 2) - 2.0 * (1.0 - x[0]),
                      200.0 * (x[1] - x[0] ** 2)])
        return float(f), g

    seen = []
    valley = lbfgs.minimize(rosenbrock, np.array([-1.2, 1.0]), max_iterations=500, ftol=0.0,
                            gtol=1e-8, callback=seen.append)
    assert np.allclose(valley.x, 1.0, atol=1e-6) and valley.nit == len(seen)
    assert all(b.fun <= a.fun for a, b in zip(seen, seen[1:], strict=False))


def _dispatched_features() -> str:
    """numpy's CPU-specific loops that this CPU runs (to be disabled in a child process)."""
    from numpy._core import _multiarray_umath as umath

    return " ".join(f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f))


@pytest.mark.skipif(not _dispatched_features(), reason="numpy runs no CPU-specific loop here")
def test_a_net_pretrained_without_numpys_cpu_specific_loops_is_the_same_net(pretrained,
                                                                            tmp_path):
    folder, _ = pretrained
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=_dispatched_features())
    done = subprocess.run([sys.executable, "-m", "anc_cli", "pretrain", "presence", "--seed", "0",
                           "--out-dir", str(tmp_path), "--quiet"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    here, there = read_artefact(folder / "presence.h5"), read_artefact(tmp_path / "presence.h5")
    assert sorted(here.datasets) == sorted(there.datasets)
    assert all(np.array_equal(here[name], there[name]) for name in here.datasets)


def test_an_evaluation_without_the_c_kernels_is_the_same_evaluation(monkeypatch):
    """Every loop with a C twin (the n-flops' tick, the nets, the sensors, a tick's chipmunk
    calls, the products) is optional: the shipped low trace's evaluation of the golden
    initial chromosome with all of them taken away (a build without a C compiler) gives the
    same score and the same game, to the bit."""
    from pathlib import Path

    from anc_cli.brain import mlp, nflop
    from anc_cli.config import ControllerConfig
    from anc_cli.evolve.fitness import evaluate
    from anc_cli.sim import bodies, sensors
    from anc_cli.stages.evolve import initial_of, load_problem

    root = Path(__file__).parent.parent
    problem = load_problem((root / "traces" / "low.h5",), root / "tests" / "golden",
                           ControllerConfig(), seed=0)[0]
    genes = initial_of(problem)
    compiled = evaluate(problem, genes, 3)
    for module, names in ((nflop, ("_compiled_substeps", "_compiled_tick")),
                          (mlp, ("_compiled_forward",)), (sensors, ("_compiled_readings",)),
                          (bodies, ("_compiled_steps", "_compiled_poses")),
                          (numerics, ("_compiled_matmul",))):
        for name in names:
            assert getattr(module, name) is not None  # built here by make install
            monkeypatch.setattr(module, name, None)
    python = evaluate(problem, genes, 3)
    assert python == compiled and python.ticks > 100
