"""The sigmoid MLP: backprop against finite differences, layout round trips, a seeded trainer."""

from __future__ import annotations

import numpy as np
import pytest

from anc_cli.brain.mlp import (
    MLP,
    TrainConfig,
    forward,
    init_mlp,
    loss_and_gradient,
    loss_floor,
    ravel,
    train,
    unravel,
)


def numerical_gradient(net: MLP, x, target, loss, decay, step=1e-6) -> np.ndarray:
    sizes, params = net.sizes, ravel(net)
    grad = np.empty_like(params)
    for k in range(params.size):
        up, down = params.copy(), params.copy()
        up[k] += step
        down[k] -= step
        above = loss_and_gradient(unravel(up, sizes), x, target, loss, decay)[0]
        below = loss_and_gradient(unravel(down, sizes), x, target, loss, decay)[0]
        grad[k] = (above - below) / (2 * step)
    return grad


@pytest.mark.parametrize("sizes", [[4, 5, 3], [3, 6, 4, 2]])
@pytest.mark.parametrize("loss", ["cross_entropy", "mse"])
@pytest.mark.parametrize("decay", [0.0, 1e-3])
def test_backprop_equals_central_differences(sizes, loss, decay):
    rng = np.random.default_rng(11)
    net = init_mlp(sizes, rng)
    net.biases = [rng.normal(size=b.shape) for b in net.biases]
    x = rng.uniform(size=(7, sizes[0]))
    target = rng.uniform(size=(7, sizes[-1]))
    analytic = ravel(loss_and_gradient(net, x, target, loss, decay)[1])
    numeric = numerical_gradient(net, x, target, loss, decay)
    relative = np.linalg.norm(analytic - numeric) / np.linalg.norm(analytic + numeric)
    assert relative < 1e-6


def test_loss_floor_is_the_loss_of_a_perfect_fit():
    target = np.array([[0.1, 0.5, 0.9]])
    perfect = MLP([np.zeros((1, 3))], [np.log(target[0] / (1.0 - target[0]))])
    value, grad = loss_and_gradient(perfect, np.zeros((1, 1)), target)
    assert value == pytest.approx(loss_floor(target), abs=1e-12)
    assert np.allclose(ravel(grad), 0.0, atol=1e-12)
    assert loss_floor(np.array([[0.0, 1.0]])) == 0.0


def test_named_arrays_and_vector_round_trip():
    net = init_mlp([5, 4, 2], np.random.default_rng(0))
    named = net.to_arrays()
    assert sorted(named) == ["W0", "W1", "b0", "b1"]
    again = MLP.from_arrays(named)
    assert all(np.array_equal(a, b) for a, b in zip(again.weights, net.weights, strict=True))
    back = unravel(ravel(net), net.sizes)
    assert np.array_equal(ravel(back), ravel(net))
    with pytest.raises(ValueError):
        unravel(ravel(net)[:-1], net.sizes)


def test_bad_layer_shapes_are_refused():
    with pytest.raises(ValueError, match="does not follow"):
        MLP.from_arrays({"W0": np.zeros((3, 4)), "b0": np.zeros(4),
                         "W1": np.zeros((5, 2)), "b1": np.zeros(2)})
    with pytest.raises(ValueError, match="missing layer array"):
        MLP.from_arrays({"W0": np.zeros((3, 4))})


def test_forward_takes_one_input_or_a_batch():
    net = init_mlp([3, 4, 2], np.random.default_rng(1))
    batch = np.random.default_rng(2).uniform(size=(5, 3))
    assert forward(net, batch).shape == (5, 2)
    assert forward(net, batch[0]).shape == (2,)
    np.testing.assert_allclose(forward(net, batch[0]), forward(net, batch)[0], rtol=1e-14)


def test_training_learns_xor_and_is_reproducible():
    x = np.array([[0, 0], [0, 1], [1, 0], [1, 1]], dtype=float)
    target = np.array([[0], [1], [1], [0]], dtype=float)
    runs = [train(init_mlp([2, 4, 1], np.random.default_rng(5)), x, target,
                  TrainConfig(max_iterations=500)) for _ in range(2)]
    assert np.array_equal(ravel(runs[0].net), ravel(runs[1].net))
    assert np.array_equal(runs[0].loss, runs[1].loss)
    assert np.all(np.abs(forward(runs[0].net, x) - target) < 0.1)
    assert runs[0].loss[-1] < runs[0].loss[0]


def test_the_c_forward_pass_gives_numpys_bits():
    """The forward pass in C (``_mlp.c``) against numpy's calls, compared with == on 3,000
    random nets of 1 to 4 layers and up to 600 units (more than its stack holds), one input
    and batches, inputs from calm to so large that exp overflows."""
    from anc_cli.brain import mlp

    assert mlp.KERNEL == "C"  # built here by make install
    draw = np.random.default_rng(7)
    for case in range(3000):
        sizes = [int(draw.integers(1, 40)) for _ in range(int(draw.integers(2, 6)))]
        if case % 500 == 0:
            sizes[1] = 600
        net = mlp.init_mlp(sizes, draw)
        for bias in net.biases:
            bias[:] = draw.normal(0.0, 3.0, bias.shape)
        shape = sizes[0] if case % 2 else (int(draw.integers(1, 5)), sizes[0])
        x = draw.normal(0.0, float(draw.choice([1.0, 10.0, 1000.0])), shape)
        got, numpy_s = mlp.forward(net, x), mlp.forward_python(net, x)
        assert got.shape == numpy_s.shape and got.tobytes() == numpy_s.tobytes(), case


def test_a_forward_pass_of_an_input_c_cannot_take_is_numpys():
    """Inputs the C pass does not take (not contiguous, not float64) go through numpy's
    calls, which give the same numbers or say what is wrong."""
    from anc_cli.brain import mlp

    net = mlp.init_mlp([4, 3, 2], np.random.default_rng(0))
    batch = np.random.default_rng(1).normal(size=(3, 8))[:, ::2]  # not contiguous
    assert mlp.forward(net, batch).tobytes() == mlp.forward_python(net, batch).tobytes()
    ints = [1, 2, 3, 4]
    assert mlp.forward(net, ints).tobytes() == mlp.forward_python(net, ints).tobytes()
    with pytest.raises(ValueError):
        mlp.forward(net, np.ones(5))
