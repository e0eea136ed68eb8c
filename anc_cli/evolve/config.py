"""The hill climber's constants (SPEC §6): mutation rates and sizes, λ, and how scores compare.

A frozen dataclass, apart from the climber's changing state (pycma's and evosax's habit); its
dict goes into every evolution artefact, and a resumed run must be asked with the same one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from anc_cli.brain.genome import INITIATOR, TOUCH, GeneLayout

COMPARES = ("mean", "paired", "stored")
SELECTIONS = ("rise", "fitness")
WIN_HEIGHTS = ("ball", "exit")
EFFORT_BASES = ("spent", "rate")  # what a win's effort gain counts (EvolveConfig.effort_basis)
POOL_SCORES = ("mean", "min", "q25")  # how the games against several partners score together
STRATEGIES = ("hill", "cma")  # the paper's climber, or CMA-ES


@dataclass(frozen=True)
class EvolveConfig:
    """The climber's constants (SPEC §6)."""

    mutation_rate: float = 0.10  # chance that a gene changes
    mutation_size: float = 0.10  # a wave gene's change is uniform in +- this
    w3_mutation_size: float = 0.50  # a W3 (or initiator) gene's change is uniform in +- this
    touch_mutation_size: float = 0.10  # the touch gene's (a threshold in summed readings)
    touch_patience: int = 0  # the touch gene's step grows by touch_mutation_size after every
    # this many mutants without a better score, and is back to it once the score rises (0:
    # never grows; see HillClimber)
    w3_patience: int = 0  # the W3 genes' step grows by w3_mutation_size after every this many
    # mutants without a better score, and is back to it once the score rises (0: never grows)
    children: int = 1  # mutants per generation (lambda)
    selection: str = "rise"  # compare by "rise" (h_f - h_i) or by "fitness" (rise clipped at 0)
    resolution: float = 0.0  # heights are compared to this, m (0: to the last bit)
    compare: str = "stored"  # "stored": the score the parent got when it was accepted (the
    # paper's rule, blind to a lucky draw); "mean": each generation replays the parent too
    # (same noise as its mutants) and the mutants must reach the mean of all its replays;
    # "paired": replayed so too, the mutants must reach this generation's replay (common
    # random numbers: a draw that drops the parent's ball moves only its own generation's bar)
    win_height: str = "ball"  # a won game's h_f: the "ball" centre at that tick, or the gap's
    # "exit" (the straight robot's top plus the radius), which no tick of flight adds to
    effort_cost: float = 0.0  # a win's gain per bend-second it did not spend, m/s (see score)
    effort_resolution: float = 0.0  # a win's effort gain is compared to this, m (0: as it is)
    effort_basis: str = "spent"  # the bend-seconds a win saved: those it did not "spend" of
    # the most the trace allows (a quicker win saves the time it did not take), or at its
    # "rate", what its mean |u - 0.5| leaves of the most over all the trace's time after the
    # release (a quicker win saves nothing by being quicker; see Evaluation.score)
    effort_clock: float = 0.0  # bend-seconds a won game also spends each second from the
    # release to its end, s/s: a price on the game's own time (0: none; see Evaluation.score)
    pool_score: str = "mean"  # against several traces: the "mean" of the games' scores, the
    # worst ("min") or the lower quartile ("q25")
    strategy: str = "hill"  # "hill": the paper's mutation-selection climber; "cma": CMA-ES
    # (pycma, anc_cli.evolve.cmaes)
    restart_after: int = 0  # a climb that has gone this many mutants without a better score
    # ends, and the next starts from the initial chromosome (0: never)
    restart_unwon: int = 0  # a climb whose parent has won no game after this many mutants
    # ends, and the next starts from the initial chromosome (0: never)
    climb_length: int = 0  # a climb ends after this many mutants (0: one climb, the budget's)
    population: int = 0  # cma's population size (0: pycma's default, 4 + 3 ln(genes))
    sigma0: float = 0.1  # cma's initial step size, in the genes' units (weights)

    def __post_init__(self) -> None:
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {SELECTIONS}, got {self.selection!r}")
        if not 0.0 < self.mutation_rate <= 1.0:
            raise ValueError(f"mutation_rate must lie in (0, 1], got {self.mutation_rate}")
        if self.children < 1:
            raise ValueError(f"children must be at least 1, got {self.children}")
        if self.compare not in COMPARES:
            raise ValueError(f"compare must be one of {COMPARES}, got {self.compare!r}")
        if self.resolution < 0.0:
            raise ValueError(f"resolution must be >= 0, got {self.resolution}")
        if self.win_height not in WIN_HEIGHTS:
            raise ValueError(f"win_height must be one of {WIN_HEIGHTS}, got {self.win_height!r}")
        if self.pool_score not in POOL_SCORES:
            raise ValueError(f"pool_score must be one of {POOL_SCORES}, got {self.pool_score!r}")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if self.strategy == "cma" and (self.compare != "stored" or self.children != 1):
            raise ValueError("cma keeps its own population (--population): it takes neither "
                             "--compare mean nor --children")
        if self.population < 0 or self.population == 1:
            raise ValueError(f"population must be 0 (the default) or at least 2, got "
                             f"{self.population}")
        if self.sigma0 <= 0.0:
            raise ValueError(f"sigma0 must be positive, got {self.sigma0}")
        if min(self.touch_patience, self.w3_patience) < 0:
            raise ValueError(f"touch_patience and w3_patience must be >= 0, got "
                             f"{self.touch_patience} and {self.w3_patience}")
        if self.strategy == "cma" and self.widens:
            raise ValueError("cma adapts its own step size: it takes neither --touch-patience "
                             "nor --w3-patience")
        if min(self.restart_after, self.restart_unwon, self.climb_length) < 0:
            raise ValueError(f"restart_after, restart_unwon and climb_length must be >= 0, "
                             f"got {self.restart_after}, {self.restart_unwon} and "
                             f"{self.climb_length}")
        if self.restarts and (self.strategy != "hill" or self.compare == "paired"):
            raise ValueError("restarts rank the climbs by their parents' scores (stored, or "
                             "the mean of their replays): they are for the hill climber "
                             "with --compare stored or mean")
        if self.effort_cost < 0.0:
            raise ValueError(f"effort_cost must be >= 0, got {self.effort_cost}")
        if self.effort_clock < 0.0:
            raise ValueError(f"effort_clock must be >= 0, got {self.effort_clock}")
        if self.effort_resolution < 0.0:
            raise ValueError(f"effort_resolution must be >= 0, got {self.effort_resolution}")
        if self.effort_basis not in EFFORT_BASES:
            raise ValueError(f"effort_basis must be one of {EFFORT_BASES}, got "
                             f"{self.effort_basis!r}")
        sizes = (self.mutation_size, self.w3_mutation_size, self.touch_mutation_size)
        if min(sizes) <= 0.0:
            raise ValueError(f"mutation sizes must be positive, got {', '.join(map(str, sizes))}")

    def widths(self, layout: GeneLayout) -> np.ndarray:
        """Each gene's mutation half-width, shape (layout.size,).

        The two blocks live on different scales. The wave genes are a pretrained fine map and
        take SPEC §6's small steps. W3 weighs the ball's position into the 3-flop against its
        neuron noise: a W3 whose every row favours *right* by 1 wins on every noise draw tried,
        and the initial rows favour a command by up to 1 either way. A held ball is a plateau
        on which the contact row drifts blindly until its command flips; steps of +-0.1 took
        thousands of mutants to cross it (docs/experiments.md, "Where the experiments stand").

        The initiator gene, if the layout has one, is also an n-flop's input weight against
        its noise and takes W3's size. Its effect is a step: with the ball touching, state 3
        wins every cycle above a weight of about 0.1 and 6 % of them at 0 (the default mode's
        spontaneous share), and it starts at 0.2, so steps of +-0.1 must cross a plateau
        before the share moves.

        The touch gene is a threshold in summed readings, whose pinned and released values lie
        0.2 apart: by default it takes the wave genes' size. Beside busy partners who press
        the ball into the body the robot stands still only with the threshold some 0.25 above
        its start, and in between a wave started mid-lift drops the ball: steps of 0.1 do not
        cross that, steps of 0.5 (``touch_mutation_size``) do, but beside passive partners
        they jump as readily to a robot that holds the ball without waving, a plateau the
        climber does not leave. A step that widens only while the climber stalls
        (``touch_patience``, :meth:`grows`) crosses the valley and not the plateau (README,
        "Partners")."""
        sizes = {"w3": self.w3_mutation_size, "wave_w0": self.mutation_size,
                 INITIATOR: self.w3_mutation_size, TOUCH: self.touch_mutation_size}
        return np.concatenate([np.full(block.size, sizes[block.name])
                               for block in layout.blocks])

    def grows(self, layout: GeneLayout) -> np.ndarray:
        """Each gene's patience, shape (layout.size,), int: its step grows after every that many
        mutants without a better score (``touch_patience`` for the touch gene, ``w3_patience``
        for W3's; 0: a fixed step)."""
        patience = {"w3": self.w3_patience, TOUCH: self.touch_patience}
        return np.concatenate([np.full(block.size, patience.get(block.name, 0), dtype=np.int64)
                               for block in layout.blocks])

    @property
    def widens(self) -> bool:
        """Whether some gene's step grows while the climber stalls (its mutants' widths then
        depend on the history's scores)."""
        return bool(self.touch_patience or self.w3_patience)

    @property
    def restarts(self) -> bool:
        """Whether the run is several climbs, each from the initial chromosome."""
        return bool(self.restart_after or self.restart_unwon or self.climb_length)

    @property
    def replays_parent(self) -> bool:
        """Whether each generation replays the parent beside its mutants ("mean", "paired")."""
        return self.compare in ("mean", "paired")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
