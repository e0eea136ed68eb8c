"""The n-flop (Shackelford 1989; SPEC §3): n sigmoid neurons in mutual inhibition, cycled by K.

Each neuron i has output y_i in (0, 1) and leaky dynamics, integrated in ``substeps`` Euler
steps per control tick (time constant ``tau`` ticks)::

    net_i = K + drive_i - sum_{j != i} y_j + noise_i
    y_i  += (dt / tau) * (sigmoid(gain * net_i) - y_i)

``drive`` is the weighted input from outside neurons (a bias). ``noise`` is white: each
substep adds N(0, noise_std^2 * dt / tau) to the net input (Euler-Maruyama), drawn from the
``numpy.random.Generator`` passed in.

The K cycle repeats every ``period`` ticks, for ever, stimulus or not: for the first
``high_ticks`` ticks K = ``k_high`` (about n: every output is driven toward 1, the "high-energy"
state); then K = ``k_low`` (almost zero: 0 < k_low < 1), and the neurons relax to the only stable
states, those with exactly one winner (net = k_low > 0 for it, k_low - 1 < 0 for the rest).
Which one wins is random, pushed by the noise, and biased by ``drive``. At the last tick of each
cycle the winner is latched: it is the n-flop's *state* for the whole next cycle.

One small discrete step used to oscillate: synchronous updates with the full leak (a neuron
jumping straight to its target) make all neurons fall and rise together. Ten substeps per tick
with tau = 1 tick follow the continuous dynamics instead.

A running :class:`NFlop` ticks in scalar arithmetic (:func:`advance_scalar`): for 3 or 5
neurons numpy's per-call cost is most of the work. It does the operations of :func:`advance`
(which batches many n-flops for statistics) in the same order, so it gives the same bits
(``tests/test_nflop.py`` checks ``==`` on random inputs). Its substeps run in C where the
package was built with a C compiler (``anc_cli/brain/_nflop.c``, the same operations in the
same order: the same bits, a tenth of the time), else in Python (:data:`KERNEL` says which).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from anc_cli.brain.training import winner_take_all
from anc_cli.numerics import matmul

try:  # built by setup.py where a C compiler was found
    from anc_cli.brain._nflop import substeps as _compiled_substeps
    from anc_cli.brain._nflop import tick as _compiled_tick
except ImportError:  # pragma: no cover - a build without one: the Python loop, the same bits
    _compiled_substeps = _compiled_tick = None
KERNEL = "Python" if _compiled_substeps is None else "C"  # where the n-flops' substeps run

WIN_ABOVE = 0.9  # a settled winner's output is above this ...
LOSE_BELOW = 0.1  # ... and every other output below this


@dataclass(frozen=True)
class NFlopConfig:
    """An n-flop's constants. Times in control ticks."""

    n: int = 5
    period: int = 30  # ticks per K cycle
    high_ticks: int = 10  # ticks of K high at the start of each cycle
    k_high: float | None = None  # None: n
    k_low: float = 0.5
    gain: float = 10.0  # sigmoid slope
    tau: float = 1.0  # neuron time constant, ticks
    substeps: int = 10  # Euler steps per tick
    noise_std: float = 0.3  # neuron noise on the net input, per sqrt(tau)

    def __post_init__(self) -> None:
        if self.n < 2:
            raise ValueError(f"an n-flop needs n >= 2 neurons, got {self.n}")
        if not 0 < self.high_ticks < self.period:
            raise ValueError("high_ticks must lie strictly between 0 and period")
        if not 0.0 < self.k_low < 1.0:
            raise ValueError(f"k_low must lie in (0, 1) for one stable winner, got {self.k_low}")
        if self.substeps < 1 or self.tau <= 0:
            raise ValueError("substeps and tau must be positive")

    @property
    def k_top(self) -> float:
        return float(self.n) if self.k_high is None else float(self.k_high)

    def k_at(self, cycle_tick: int) -> float:
        """K at tick ``cycle_tick`` (0 .. period - 1) of a cycle."""
        return self.k_top if cycle_tick < self.high_ticks else self.k_low

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @functools.cached_property
    def kick_scale(self) -> float:
        """The standard deviation of one substep's noise kick, ``noise_std * sqrt(dt / tau)``
        (worked out once: it is asked for every tick)."""
        return self.noise_std * np.sqrt(1.0 / (self.tau * self.substeps))


def advance(cfg: NFlopConfig, outputs: np.ndarray, k: float, drive: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
    """One control tick (``cfg.substeps`` Euler steps) of outputs (..., n) at K = ``k``.

    The tick's noise is drawn at once, substep by substep in order, shape (substeps, ..., n).
    """
    rate = 1.0 / (cfg.tau * cfg.substeps)
    noise = rng.normal(0.0, cfg.kick_scale, size=(cfg.substeps, *outputs.shape))
    excitation = k + drive  # net_i = K + drive_i - (sum_j y_j - y_i) + noise_i
    for kick in noise:
        net = excitation + kick + outputs - outputs.sum(axis=-1, keepdims=True)
        outputs = outputs + rate * (expit(cfg.gain * net) - outputs)
    return outputs


def advance_scalar(cfg: NFlopConfig, outputs: list[float], k: float, drive: list[float],
                   kicks: list[float]) -> list[float]:
    """:func:`advance` for one n-flop in Python floats, given the tick's noise ``kicks``
    (substeps * n numbers, substep by substep, as :func:`advance` draws them): per substep
    ``net_i = ((K + drive_i) + kick_i + y_i) - sum_j y_j`` and
    ``y_i + rate * (expit(gain * net_i) - y_i)``, the sum taken left to right as numpy takes
    it for fewer than 8 numbers (Python's own ``sum`` of floats is compensated from 3.12 on,
    and would give other bits) and the sigmoid written out as
    :func:`expit_scalar` computes it (``-gain * x`` is ``-(gain * x)`` to the bit)."""
    rate, minus_gain = 1.0 / (cfg.tau * cfg.substeps), -cfg.gain
    excitations = [k + d for d in drive]  # K + drive_i
    substeps = _python_substeps if _compiled_substeps is None else _compiled_substeps
    return substeps(outputs, excitations, kicks, rate, minus_gain)


def _python_substeps(outputs: list[float], excitations: list[float], kicks: list[float],
                     rate: float, minus_gain: float) -> list[float]:
    """The substeps of :func:`advance_scalar` in Python (what ``_nflop.c`` does in C, with
    the same arguments and the same bits): a new list of the outputs after them."""
    neurons = list(enumerate(excitations))
    try:
        return _substeps(list(outputs), neurons, kicks, rate, minus_gain)
    except OverflowError:  # a net input so negative that exp overflows: expit gives 0 there
        return _substeps(list(outputs), neurons, kicks, rate, minus_gain, _sigmoid_of_minus)


def _substeps(values: list[float], neurons: list[tuple[int, float]], kicks: list[float],
              rate: float, minus_gain: float, sigmoid=None) -> list[float]:
    """The Euler substeps of :func:`advance_scalar`, in place on ``values``. Each neuron's
    update reads only its own output and the substep's total (taken before the updates), so
    updating in place is updating all at once. ``sigmoid(minus_gain * net)``, when given,
    replaces the inlined ``1 / (1 + exp(minus_gain * net))`` (a call per neuron and substep
    would be a third of the tick)."""
    exp, n = math.exp, len(values)
    for start in range(0, len(kicks), n):
        total = values[0]  # left to right, as numpy sums fewer than 8 numbers
        for value in values[1:]:
            total += value
        for i, excitation in neurons:
            y = values[i]
            x = minus_gain * ((excitation + kicks[start + i] + y) - total)
            target = 1.0 / (1.0 + exp(x)) if sigmoid is None else sigmoid(x)
            values[i] = y + rate * (target - y)
    return values


def _sigmoid_of_minus(x: float) -> float:
    """``expit(-x)``, as scipy gives it: 0 where ``exp(x)`` overflows."""
    return expit_scalar(-x)


class NoiseStream:
    """The n-flops' noise kicks, N(0, ``scale``^2), drawn from ``rng`` ``block`` at a time and
    served in order as Python floats.

    The k-th number served is the k-th that ``rng.normal(0.0, scale, size=...)`` calls would
    give one tick at a time: a Generator fills a request in order and keeps nothing between
    calls, so one call of 4096 is 4096 calls of one. The Generator has then drawn ahead, so
    nothing else may draw from it.
    """

    def __init__(self, rng: np.random.Generator, scale: float, block: int = 4096) -> None:
        self.rng, self.scale, self.block = rng, scale, block
        self._drawn: list[float] = []
        self._next = 0

    def take(self, count: int) -> list[float]:
        """The next ``count`` kicks."""
        end = self._next + count
        if end > len(self._drawn):
            rest = self._drawn[self._next:]
            self._drawn = rest + self.rng.normal(0.0, self.scale,
                                                 size=max(self.block, count)).tolist()
            self._next, end = 0, count
        kicks = self._drawn[self._next:end]
        self._next = end
        return kicks


def tick_kicks(cfg: NFlopConfig, noise: np.random.Generator | NoiseStream) -> list[float]:
    """One tick's noise kicks (substeps * n) for an n-flop, from a Generator or a stream of
    the same scale."""
    count = cfg.substeps * cfg.n
    if isinstance(noise, NoiseStream):
        if noise.scale != cfg.kick_scale:
            raise ValueError(f"a noise stream of scale {noise.scale} for an n-flop of scale "
                             f"{cfg.kick_scale}")
        return noise.take(count)
    return noise.normal(0.0, cfg.kick_scale, size=count).tolist()


def expit_scalar(x: float) -> float:
    """scipy's ``expit`` for one float, bit for bit: 1 / (1 + exp(-x)); 0 where exp(-x)
    overflows, as scipy's gives."""
    try:
        return 1.0 / (1.0 + math.exp(-x))
    except OverflowError:
        return 0.0


def winner_of(outputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The index of the largest output and whether it is a settled one-winner state."""
    return np.argmax(outputs, axis=-1), winner_take_all(outputs, WIN_ABOVE, LOSE_BELOW)


@dataclass(frozen=True)
class NFlopTick:
    """What an n-flop did in one tick."""

    outputs: np.ndarray  # (n,) neuron outputs after the tick
    k: float  # the K it ran at
    state: int  # the latched winner of the last completed cycle (0-based; -1 before the first)
    settled: bool  # whether that latched winner was a clean one-winner state
    cycle_end: bool  # this tick completed a cycle (state and settled were just latched)
    activity: float  # sum of the outputs: the energy bookkeeping of SPEC §5


class NFlop:
    """A running n-flop: call :meth:`advance` (or :meth:`step`, which also says what the tick
    did) once per control tick with the outside inputs.

    ``input_weights`` (m, n) weight m outside neurons (a constant-1 line, a detector's output,
    a predictor's 16 outputs, ...) into the n neurons: the drive is ``inputs @ input_weights``.
    Without them, the inputs are the drive (n,) itself.
    """

    def __init__(self, cfg: NFlopConfig, input_weights: np.ndarray | None = None) -> None:
        if input_weights is not None and (input_weights.ndim != 2
                                          or input_weights.shape[1] != cfg.n):
            raise ValueError(f"input weights must have shape (inputs, {cfg.n}), "
                             f"got {input_weights.shape}")
        self.cfg = cfg
        self.input_weights = (None if input_weights is None
                              else np.ascontiguousarray(input_weights, dtype=float))
        self.values = [0.5] * cfg.n  # the neuron outputs, as Python floats
        self._rate, self._minus_gain = 1.0 / (cfg.tau * cfg.substeps), -cfg.gain
        self._k = [cfg.k_at(cycle_tick) for cycle_tick in range(cfg.period)]  # K by cycle tick
        self._checked: NoiseStream | None = None  # the stream whose scale was checked
        self.tick = 0
        self.state = -1
        self.settled = False
        self.cycle_end = False  # the last tick completed a cycle

    @property
    def outputs(self) -> np.ndarray:
        """The neuron outputs (n,)."""
        return np.array(self.values)

    @property
    def activity(self) -> float:
        """The sum of the outputs: the energy bookkeeping of SPEC §5."""
        return float(self.outputs.sum())

    def drive(self, inputs: np.ndarray | float) -> np.ndarray:
        """The drive (n,) of each neuron from the outside inputs."""
        if self.input_weights is not None:
            return matmul(inputs, self.input_weights)
        return np.broadcast_to(np.asarray(inputs, dtype=float), (self.cfg.n,))

    def advance(self, inputs: np.ndarray | float,
                noise: np.random.Generator | NoiseStream) -> bool:
        """Advance one tick with the outside ``inputs`` (the neuron noise from ``noise``, a
        Generator or a :class:`NoiseStream`: the same numbers); True when it completed a cycle
        and latched a new state."""
        cfg = self.cfg
        cycle_tick = self.tick % cfg.period
        if _compiled_tick is not None and self.input_weights is not None:
            # the drive, the excitations and the substeps in one C call (the same bits as
            # the calls below: numpy's per-call cost was most of an n-flop's tick)
            self.values = _compiled_tick(self.values, self._k[cycle_tick],
                                         np.ascontiguousarray(inputs, dtype=float),
                                         self.input_weights, self._kicks(noise), self._rate,
                                         self._minus_gain)
        else:
            drive = self.drive(inputs).tolist()
            self.values = advance_scalar(cfg, self.values, self._k[cycle_tick], drive,
                                         self._kicks(noise))
        self.tick += 1
        self.cycle_end = cycle_tick == cfg.period - 1
        if self.cycle_end:
            winner, settled = winner_of(self.outputs)
            self.state, self.settled = int(winner), bool(settled)
        return self.cycle_end

    def _kicks(self, noise: np.random.Generator | NoiseStream) -> list[float]:
        """This tick's kicks (:func:`tick_kicks`), a stream's scale checked once, not every
        tick."""
        if noise is self._checked:
            return noise.take(self.cfg.substeps * self.cfg.n)
        if isinstance(noise, NoiseStream):
            self._checked = noise
        return tick_kicks(self.cfg, noise)

    def step(self, inputs: np.ndarray | float,
             noise: np.random.Generator | NoiseStream) -> NFlopTick:
        """:meth:`advance`, and what the tick did."""
        k = self.cfg.k_at(self.tick % self.cfg.period)
        self.advance(inputs, noise)
        return NFlopTick(outputs=self.outputs, k=k, state=self.state, settled=self.settled,
                         cycle_end=self.cycle_end, activity=self.activity)


def run_cycles(cfg: NFlopConfig, cycles: int, rng: np.random.Generator, flops: int = 1,
               drive: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Run ``flops`` independent n-flops side by side for ``cycles`` K cycles each.

    Returns the winners (cycles, flops) and their settled flags (cycles, flops), latched at the
    end of every cycle. The same dynamics as :class:`NFlop`, batched for statistics.
    """
    outputs = np.full((flops, cfg.n), 0.5)
    drive = np.broadcast_to(np.asarray(drive, dtype=float), (flops, cfg.n))
    winners = np.empty((cycles, flops), dtype=int)
    settled = np.empty((cycles, flops), dtype=bool)
    for cycle in range(cycles):
        for cycle_tick in range(cfg.period):
            outputs = advance(cfg, outputs, cfg.k_at(cycle_tick), drive, rng)
        winners[cycle], settled[cycle] = winner_of(outputs)
    return winners, settled
