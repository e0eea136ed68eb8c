"""CMA-ES beside the paper's climber: ``anc evolve --strategy cma`` (pycma's
``cma.CMAEvolutionStrategy``, ask/tell).

:class:`CMAStrategy` speaks the climber's ask/tell over a :class:`ClimbState`, so the run loop,
the evaluators (local processes or a Dask cluster), the artefact, the report and the replay
are the hill climber's. The state's parent is the best chromosome evaluated so far (an
"accepted" one is each new best, ties included, as the climber keeps a mutant that scores at
least the parent), and every evaluation's score is kept (``ClimbState.scores``).

Randomness: pycma draws its samples through its ``randn`` option, here generation g's own
stream (seed, "cma", g) (:mod:`anc_cli.seeding`), never global ``np.random`` (its ``seed``
option is NaN: pycma then seeds nothing); evaluation i plays with its own noise stream i.
No pickles: a resumed run rebuilds the strategy by asking and telling it the stored scores
again, generation by generation, which draws the same samples and so ends in the same state:
a resumed run is the uninterrupted one, and the result does not depend on the workers.
Generations are not guessed ahead (each depends on the last one told); a generation's
``popsize`` games run side by side.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cma
import numpy as np

from anc_cli.evolve.climber import Candidate, ClimbState
from anc_cli.evolve.config import EvolveConfig
from anc_cli.seeding import run_stream

if TYPE_CHECKING:
    from anc_cli.evolve.fitness import Evaluation


def default_population(genes: int) -> int:
    """pycma's default population size for ``genes`` dimensions: 4 + floor(3 ln n)."""
    return 4 + int(3 * math.log(genes))


class _GenerationNormals:
    """pycma's ``randn``: standard normals of shape ``(rows, columns)`` from the stream of
    the generation being asked (:meth:`start` it before each ask)."""

    def __init__(self, seed: int) -> None:
        self.seed, self._rng = seed, None

    def start(self, generation: int) -> None:
        self._rng = run_stream(self.seed, "cma", generation)

    def __call__(self, *shape: int) -> np.ndarray:
        if self._rng is None:
            raise RuntimeError("no generation set: CMAStrategy asks in order")
        return self._rng.standard_normal(shape)


class CMAStrategy:
    """CMA-ES over a :class:`ClimbState`: ``cfg.population`` (or pycma's default) samples a
    generation, ``cfg.sigma0`` the initial step size (the genes' units: weights). A run with
    an evaluations budget ends at the first whole generation that reaches it."""

    lookahead = False  # generation g + 1 is made from generation g's scores

    def __init__(self, cfg: EvolveConfig, state: ClimbState, seed: int,
                 initial: np.ndarray) -> None:
        if cfg.strategy != "cma":
            raise ValueError(f"a {cfg.strategy} run's config for a cma strategy")
        self.cfg, self.state, self.seed = cfg, state, seed
        self.population = cfg.population or default_population(np.asarray(initial).size)
        self._normals = _GenerationNormals(seed)
        self._es = cma.CMAEvolutionStrategy(
            np.asarray(initial, dtype=float), cfg.sigma0,
            {"popsize": self.population, "seed": np.nan, "randn": self._normals,
             "verbose": -9, "verb_log": 0, "verb_disp": 0, "tolflatfitness": np.inf,
             "maxiter": np.inf, "maxfevals": np.inf, "tolfun": 0, "tolfunhist": 0,
             "tolx": 0, "tolstagnation": np.inf})
        self._asked: list[np.ndarray] | None = None
        self._replay_history()

    def _replay_history(self) -> None:
        """Tell the strategy the stored generations again (a resumed run)."""
        scores, size = self.state.scores, self.population
        if len(scores) != self.state.evaluations or len(scores) % size:
            raise ValueError(f"a cma run's {len(scores)} stored scores do not fill its "
                             f"{self.state.evaluations} evaluations in generations of {size}")
        for generation in range(len(scores) // size):
            solutions = self._ask_generation(generation)
            told = scores[generation * size:(generation + 1) * size]
            self._es.tell(solutions, [-s for s in told])

    def _ask_generation(self, generation: int) -> list[np.ndarray]:
        self._normals.start(generation)
        return [np.asarray(x, dtype=float) for x in self._es.ask()]

    def ask(self, ahead: int = 0) -> list[Candidate]:
        """The next generation's ``popsize`` samples, evaluations ``evaluations + 1`` on."""
        if ahead:
            raise ValueError("cma cannot ask past a generation it has not been told")
        generation = self.state.evaluations // self.population
        self._asked = self._ask_generation(generation)
        first, version = self.state.evaluations + 1, self.state.version
        return [Candidate(first + k, genes, first + k, version=version)
                for k, genes in enumerate(self._asked)]

    def tell(self, candidates: list[Candidate], results: list[Evaluation]) -> bool:
        """Take the generation's results (in order); True if a new best was found."""
        if self._asked is None or len(candidates) != len(self._asked):
            raise ValueError("tell the generation last asked, whole")
        scores = [r.score(self.cfg) for r in results]
        self._es.tell(self._asked, [-s for s in scores])
        self._asked = None
        state = self.state
        state.scores.extend(scores)
        state.evaluations += len(results)
        best = max(range(len(results)), key=lambda k: (scores[k], -k))
        if scores[best] < state.parent_score:
            return False
        state.accept(candidates[best], results[best], scores[best], self.cfg)
        return True
