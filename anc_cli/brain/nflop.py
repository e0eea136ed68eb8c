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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from anc_cli.brain.training import winner_take_all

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


def advance(cfg: NFlopConfig, outputs: np.ndarray, k: float, drive: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
    """One control tick (``cfg.substeps`` Euler steps) of outputs (..., n) at K = ``k``.

    The tick's noise is drawn at once, substep by substep in order, shape (substeps, ..., n).
    """
    rate = 1.0 / (cfg.tau * cfg.substeps)
    noise = rng.normal(0.0, cfg.noise_std * np.sqrt(rate), size=(cfg.substeps, *outputs.shape))
    excitation = k + drive  # net_i = K + drive_i - (sum_j y_j - y_i) + noise_i
    for kick in noise:
        net = excitation + kick + outputs - outputs.sum(axis=-1, keepdims=True)
        outputs = outputs + rate * (expit(cfg.gain * net) - outputs)
    return outputs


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
    """A running n-flop: call :meth:`step` once per control tick with the outside inputs.

    ``input_weights`` (m, n) weight m outside neurons (a constant-1 line, a detector's output,
    a predictor's 16 outputs, ...) into the n neurons: the drive is ``inputs @ input_weights``.
    Without them, :meth:`step` takes the drive (n,) itself.
    """

    def __init__(self, cfg: NFlopConfig, input_weights: np.ndarray | None = None) -> None:
        if input_weights is not None and (input_weights.ndim != 2
                                          or input_weights.shape[1] != cfg.n):
            raise ValueError(f"input weights must have shape (inputs, {cfg.n}), "
                             f"got {input_weights.shape}")
        self.cfg = cfg
        self.input_weights = input_weights
        self.outputs = np.full(cfg.n, 0.5)
        self.tick = 0
        self.state = -1
        self.settled = False

    def drive(self, inputs: np.ndarray | float) -> np.ndarray:
        """The drive (n,) of each neuron from the outside inputs."""
        if self.input_weights is not None:
            return np.asarray(inputs, dtype=float) @ self.input_weights
        return np.broadcast_to(np.asarray(inputs, dtype=float), (self.cfg.n,))

    def step(self, inputs: np.ndarray | float, rng: np.random.Generator) -> NFlopTick:
        """Advance one tick with the outside ``inputs``; the neuron noise comes from ``rng``."""
        cycle_tick = self.tick % self.cfg.period
        k = self.cfg.k_at(cycle_tick)
        drive = self.drive(inputs)
        self.outputs = advance(self.cfg, self.outputs, k, drive, rng)
        self.tick += 1
        cycle_end = cycle_tick == self.cfg.period - 1
        if cycle_end:
            winner, settled = winner_of(self.outputs)
            self.state, self.settled = int(winner), bool(settled)
        return NFlopTick(outputs=self.outputs.copy(), k=k, state=self.state,
                         settled=self.settled, cycle_end=cycle_end,
                         activity=float(self.outputs.sum()))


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
