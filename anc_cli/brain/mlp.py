"""A sigmoid multilayer perceptron with analytic gradients and a seeded trainer (SPEC §3).

Every layer, hidden and output, is ``a' = sigmoid(a @ W + b)``; ``W`` has shape (inputs,
outputs), ``b`` (outputs,). The same :func:`forward` serves training, the controller and replay:
a single input of shape (inputs,) or a batch of shape (samples, inputs).

The loss is the cross-entropy of the sigmoid outputs (or the mean squared error), averaged over
samples. :func:`loss_and_gradient` gives it and its exact gradient by backpropagation;
:func:`train` minimises it with L-BFGS (:mod:`anc_cli.brain.lbfgs`), deterministic, so one seed
gives one set of weights; every product is :func:`anc_cli.numerics.matmul`, so it gives them on
any CPU.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import expit, log_expit

from anc_cli.brain import lbfgs
from anc_cli.numerics import log, matmul

try:  # built by setup.py where a C compiler was found (optional: the same bits without it)
    from anc_cli.brain._mlp import forward_into as _compiled_forward
except ImportError:  # pragma: no cover - a build without one: numpy's calls, the same bits
    _compiled_forward = None
KERNEL = "Python" if _compiled_forward is None else "C"  # where forward passes run


@dataclass
class MLP:
    """Layer weights ``weights[l]`` (n_l, n_l+1) and biases ``biases[l]`` (n_l+1,)."""

    weights: list[np.ndarray]
    biases: list[np.ndarray]

    @property
    def sizes(self) -> list[int]:
        """Units per layer, input first: e.g. [16, 9, 16]."""
        return [self.weights[0].shape[0]] + [w.shape[1] for w in self.weights]

    def copy(self) -> MLP:
        return MLP([w.copy() for w in self.weights], [b.copy() for b in self.biases])

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain named arrays: ``W0``, ``b0``, ``W1``, ``b1``, ..."""
        named = {}
        for layer, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            named[f"W{layer}"], named[f"b{layer}"] = w, b
        return named

    @classmethod
    def from_arrays(cls, named: dict[str, np.ndarray]) -> MLP:
        """The inverse of :meth:`to_arrays`; ValueError when the shapes do not chain."""
        layers = sum(1 for name in named if name.startswith("W"))
        try:
            weights = [np.asarray(named[f"W{k}"], dtype=float) for k in range(layers)]
            biases = [np.asarray(named[f"b{k}"], dtype=float) for k in range(layers)]
        except KeyError as err:
            raise ValueError(f"missing layer array {err.args[0]}") from None
        check_shapes(weights, biases)
        return cls(weights, biases)


def check_shapes(weights: Sequence[np.ndarray], biases: Sequence[np.ndarray]) -> None:
    """ValueError unless the layers chain: W_l (n_l, n_l+1), b_l (n_l+1,)."""
    if not weights:
        raise ValueError("a net needs at least one layer")
    for layer, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if w.ndim != 2 or b.shape != (w.shape[1],):
            raise ValueError(f"layer {layer}: W {w.shape} and b {b.shape} do not match")
        if layer and w.shape[0] != weights[layer - 1].shape[1]:
            raise ValueError(f"layer {layer}: W {w.shape} does not follow layer {layer - 1}")


def init_mlp(sizes: Sequence[int], rng: np.random.Generator) -> MLP:
    """Random weights ~ N(0, 1/fan_in) and zero biases for layer sizes ``sizes``."""
    weights = [rng.normal(0.0, 1.0 / np.sqrt(n_in), size=(n_in, n_out))
               for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True)]
    biases = [np.zeros(n_out) for n_out in sizes[1:]]
    return MLP(weights, biases)


def forward(net: MLP, x: np.ndarray) -> np.ndarray:
    """The net's output for input ``x``, shape (inputs,) or (samples, inputs): the last of
    :func:`activations`, by the same operations, keeping no layer. In C where the package was
    built with a compiler (``anc_cli/brain/_mlp.c``: the same operations in the same order,
    the same bits; a controller's tick asks for three small nets, and numpy's five calls a
    layer were most of their cost), else :func:`forward_python`."""
    x = np.asarray(x, dtype=float)
    if _compiled_forward is None or x.ndim not in (1, 2):
        return forward_python(net, x)
    rows = x.reshape(1, -1) if x.ndim == 1 else x
    out = np.empty((rows.shape[0], net.weights[-1].shape[1]))
    try:
        _compiled_forward(rows, net.weights, net.biases, out)
    except (ValueError, BufferError, TypeError):  # not contiguous float64, or not chaining:
        return forward_python(net, x)  # numpy's calls say what is wrong, or do it anyway
    return out[0] if x.ndim == 1 else out


def forward_python(net: MLP, x: np.ndarray) -> np.ndarray:
    """:func:`forward` by numpy's calls (what ``_mlp.c`` does in C, the same bits)."""
    out = np.asarray(x, dtype=float)
    for w, b in zip(net.weights, net.biases, strict=True):
        out = expit(matmul(out, w) + b)
    return out


def activations(net: MLP, x: np.ndarray) -> list[np.ndarray]:
    """Every layer's output, the input first."""
    layers = [np.asarray(x, dtype=float)]
    for w, b in zip(net.weights, net.biases, strict=True):
        layers.append(expit(matmul(layers[-1], w) + b))
    return layers


LOSSES = ("cross_entropy", "mse")


def loss_and_gradient(net: MLP, x: np.ndarray, target: np.ndarray,
                      loss: str = "cross_entropy",
                      weight_decay: float = 0.0) -> tuple[float, MLP]:
    """The mean loss on a batch (samples, inputs) -> (samples, outputs), and its gradient.

    ``cross_entropy``: sum over outputs of -t log y - (1 - t) log(1 - y), the natural loss of a
    sigmoid output (its gradient does not vanish when an output saturates on the wrong side).
    ``mse``: half the sum of squared errors. Both are averaged over samples. ``weight_decay``
    adds ``0.5 * weight_decay * sum(W**2)`` over every weight matrix (not the biases), which
    keeps the weights finite when targets are exactly 0 or 1. The gradient is an :class:`MLP`
    of the same shapes.
    """
    layers = [np.asarray(x, dtype=float)]
    pre = []
    for w, b in zip(net.weights, net.biases, strict=True):
        pre.append(matmul(layers[-1], w) + b)
        layers.append(expit(pre[-1]))
    samples = layers[0].shape[0]
    error = layers[-1] - target
    if loss == "cross_entropy":
        value = float(np.sum(-log_expit(-pre[-1]) - target * pre[-1])) / samples  # log(1+e^z)
        delta = error / samples
    elif loss == "mse":
        value = 0.5 * float(np.sum(error * error)) / samples
        delta = error * layers[-1] * (1.0 - layers[-1]) / samples
    else:
        raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
    if weight_decay:
        value += 0.5 * weight_decay * sum(float(np.sum(w * w)) for w in net.weights)
    grad_w: list[np.ndarray] = []
    grad_b: list[np.ndarray] = []
    for layer in range(len(net.weights) - 1, -1, -1):
        grad_w.insert(0, matmul(layers[layer].T, delta) + weight_decay * net.weights[layer])
        grad_b.insert(0, delta.sum(axis=0))
        if layer:
            below = layers[layer]
            delta = matmul(delta, net.weights[layer].T) * below * (1.0 - below)
    return value, MLP(grad_w, grad_b)


def loss_floor(target: np.ndarray, loss: str = "cross_entropy") -> float:
    """The smallest possible mean loss for ``target``: the targets' own entropy (0 for mse)."""
    if loss == "mse":
        return 0.0
    t = np.clip(np.asarray(target, dtype=float), 1e-300, 1.0)
    u = np.clip(1.0 - np.asarray(target, dtype=float), 1e-300, 1.0)
    entropy = -(np.asarray(target) * log(t) + (1.0 - np.asarray(target)) * log(u))
    return float(np.sum(entropy)) / len(target)


def ravel(net: MLP) -> np.ndarray:
    """All parameters in one vector: W0, b0, W1, b1, ... each flattened in C order."""
    return np.concatenate([p.ravel() for w, b in zip(net.weights, net.biases, strict=True)
                           for p in (w, b)])


def unravel(vector: np.ndarray, sizes: Sequence[int]) -> MLP:
    """The inverse of :func:`ravel` for layer sizes ``sizes``."""
    weights, biases, at = [], [], 0
    for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True):
        weights.append(vector[at:at + n_in * n_out].reshape(n_in, n_out))
        at += n_in * n_out
        biases.append(vector[at:at + n_out].copy())
        at += n_out
    if at != vector.size:
        raise ValueError(f"vector of {vector.size} parameters does not fit sizes {list(sizes)}")
    return MLP(weights, biases)


@dataclass(frozen=True)
class TrainConfig:
    """How a net is trained: L-BFGS iterations (:mod:`anc_cli.brain.lbfgs`) and the tolerance
    that ends it early."""

    max_iterations: int = 2000
    tolerance: float = 1e-12  # on the loss's relative decrease (scipy's ftol, the same rule)
    loss: str = "cross_entropy"
    weight_decay: float = 1e-5

    def to_dict(self) -> dict:
        return {"optimizer": "L-BFGS (anc_cli.brain.lbfgs: the same bits on any CPU)",
                "max_iterations": self.max_iterations,
                "tolerance": self.tolerance, "loss": self.loss,
                "weight_decay": self.weight_decay,
                "curve": "mean loss above its floor (the targets' entropy), per iteration"}


@dataclass
class TrainResult:
    """A trained net and its curve: the loss above its floor before training and after every
    iteration (so a perfect fit tends to 0)."""

    net: MLP
    loss: np.ndarray
    iterations: int
    message: str
    extra: dict = field(default_factory=dict)


ProgressFn = Callable[[int, int, float], None]
"""Called after each iteration with (iteration, max_iterations, loss)."""


def train(net: MLP, x: np.ndarray, target: np.ndarray, cfg: TrainConfig | None = None,
          progress: ProgressFn | None = None) -> TrainResult:
    """Minimise the training loss (plus weight decay) from ``net``'s weights, left unchanged."""
    cfg = cfg or TrainConfig()
    sizes = net.sizes
    x = np.asarray(x, dtype=float)
    target = np.asarray(target, dtype=float)

    floor = loss_floor(target, cfg.loss)

    def objective(vector: np.ndarray) -> tuple[float, np.ndarray]:
        loss, grad = loss_and_gradient(unravel(vector, sizes), x, target, cfg.loss,
                                       cfg.weight_decay)
        return loss, ravel(grad)

    curve = [objective(ravel(net))[0] - floor]

    def after_iteration(reached: lbfgs.Minimum) -> None:
        curve.append(float(reached.fun) - floor)
        if progress is not None:
            progress(len(curve) - 1, cfg.max_iterations, curve[-1])

    result = lbfgs.minimize(objective, ravel(net), max_iterations=cfg.max_iterations,
                            ftol=cfg.tolerance, gtol=1e-12, callback=after_iteration)
    return TrainResult(net=unravel(result.x, sizes), loss=np.array(curve),
                       iterations=int(result.nit), message=result.message)
