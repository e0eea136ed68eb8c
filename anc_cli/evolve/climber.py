"""Mutation-selection hill climbing on the 192 genes (193 with the initiator gene; SPEC §6, paper
sections 7-8).

The climber speaks ask/tell: :meth:`HillClimber.ask` gives the next generation's λ mutants of
the parent, :meth:`HillClimber.tell` takes their results and keeps the best one if it scores at
least as well as the parent (λ = 1 is the paper's (1+1)). The score is the ball's rise
h_f - h_i (``selection="rise"``, the default) or SPEC §6's fitness, the rise clipped at 0
(``selection="fitness"``). Clipped, every dropped or held ball scores the same 0, the climber
accepts every such mutant and drifts, and the drift wears the pretrained wave away; the
unclipped rise still prefers a held ball to a dropped one. The fitness is what is reported.
Scores can be compared to a resolution (``resolution``, m). The parent's score is the one it
had when accepted (``compare="stored"``, the paper's rule) or, with ``compare="mean"``, the
mean of it and of a replay of the parent in every generation since (same noise as the
generation's mutants), so a parent that won by a lucky draw is found out. With
``compare="paired"`` the parent is replayed so too, but a generation's mutants face its replay
on their own draw (common random numbers), not the mean: a draw that drops the parent's ball
lowers only its own generation's bar; the mean is still kept, as the parent's score. With
``touch_patience`` (``w3_patience``) the touch gene's (W3's) step widens while no mutant
scores better (:func:`grown`), which depends on nothing but the history. With
``restart_after``, ``restart_unwon`` or ``climb_length`` the run is several climbs: a climb
that has stalled that long, whose parent has won no game after that many mutants, or that has
run that many, ends, and the next starts from the initial chromosome (random-restart hill
climbing); the best is the best climb's parent by its score (:meth:`ClimbState.best`).

Randomness is indexed, never carried: evaluation i (0 is the initial chromosome, mutants count
from 1) draws its mutation from the stream (seed, "mutation", i) and its neuron noise from
(seed, "noise", :func:`noise_index` (i)): i itself, or with ``"mean"`` its generation's first
index (:mod:`anc_cli.seeding`). So a run depends on nothing but its seed and its inputs: not on
the number of workers, not on where it was stopped and resumed, and any evaluation can be
replayed exactly from its index.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from anc_cli.evolve.config import EvolveConfig
from anc_cli.seeding import run_stream
from anc_cli.sim.game import WON

if TYPE_CHECKING:  # the climber reads results, it never plays a game: no physics imported
    from anc_cli.evolve.fitness import Evaluation


def noise_index(index: int, cfg: EvolveConfig) -> int:
    """The noise stream evaluation ``index`` ran with: its own, or (the parent replayed) its
    generation's, which its siblings and the replayed parent share. Evaluation 0 is the
    initial one."""
    if index == 0 or not cfg.replays_parent:
        return index
    return index - (index - 1) % cfg.children


def replayed_score(score: float, samples: int, replays: Sequence[Evaluation],
                   cfg: EvolveConfig) -> tuple[float, int]:
    """The parent's score (m) and its count of samples once this generation's replays are in:
    the running mean of its score when accepted and every replay since, in replay order."""
    for again in replays:
        score = (samples * score + again.score(cfg)) / (samples + 1)
        samples += 1
    return score, samples


AT_MOST_M = 1e-9  # a replayed parent's mean within this of the most is at it, m (a nanometre:
# far below any resolution; the running mean of n equal scores can miss them by an ulp)


def at_most(score: float, most: float | None, replays_parent: bool) -> bool:
    """Whether a parent's ``score`` (m) is ``most``, the most any chromosome can score: to the
    bit for a stored score, to :data:`AT_MOST_M` for the mean of replays."""
    if most is None:
        return False
    return score >= most - AT_MOST_M if replays_parent else score >= most


def generation_bar(score: float, replays: Sequence[Evaluation], cfg: EvolveConfig) -> float:
    """What a generation's mutants must reach, m, given the parent's ``score`` with this
    generation's replays in (:func:`replayed_score`): that score, or (``compare="paired"``)
    the parent's one replay on the mutants' draw."""
    if cfg.compare != "paired":
        return score
    if len(replays) != 1:
        raise ValueError(f"a paired generation replays its parent once, got {len(replays)}")
    return replays[0].score(cfg)


def mutation(widths: np.ndarray, cfg: EvolveConfig, seed: int, index: int) -> np.ndarray:
    """The change evaluation ``index`` makes to its parent, shape of ``widths`` (each gene's
    half-width, :meth:`EvolveConfig.widths`, or :func:`grown` from them)."""
    rng = run_stream(seed, "mutation", index)
    changed = rng.random(widths.size) < cfg.mutation_rate
    return np.where(changed, rng.uniform(-widths, widths), 0.0)


GROWTH_CAP = 8  # the most a growing step is multiplied by: 8 x 0.1 spans, from the touch
# gene's start, every summed reading a game gives and more


def grown(widths: np.ndarray, grows: np.ndarray | None, cfg: EvolveConfig,
          stalled: int) -> np.ndarray:
    """The half-widths of a mutant asked after ``stalled`` mutants without a better score:
    each gene with a patience p in ``grows`` (:meth:`EvolveConfig.grows`) takes its step
    times 1 + stalled // p (at most :data:`GROWTH_CAP`), the others their own (shape of
    ``widths``).

    A variable neighbourhood, as in variable neighbourhood search: the step widens while the
    near mutants fail and is back to its size once one scores better. Beside busy partners
    the robot that stands still lies some 0.25 above the touch gene's start, across a
    valley that steps of 0.1 never cross (README, "Partners"). Beside passive partners a
    lift stops short where one W3 row near the top commands *stop* or *left*: its *right*
    weight must rise by 0.6 to 1.5 at once, more than one step of 0.5 moves it, and the
    steps on the way change no game (docs/partners.md, "The plateau, and the price fitted
    to eight"). A climber still climbing never widens. The uniform draws are the same as
    at the base step, only scaled."""
    if grows is None or not cfg.widens:
        return widths
    factor = np.minimum(1 + stalled // np.maximum(grows, 1), GROWTH_CAP)
    return np.where(grows > 0, widths * factor, widths)


def step_of(widths: np.ndarray, grows: np.ndarray | None, cfg: EvolveConfig, index: int,
            rise: int) -> np.ndarray:
    """The half-widths mutant ``index`` is drawn with, its parent's score having last risen
    at evaluation ``rise``: the mutants between them stalled (:func:`grown`)."""
    return grown(widths, grows, cfg, index - rise - 1)


def last_rises(evaluations: Sequence[int], scores: Sequence[float],
               climbs: Sequence[int] | None = None) -> list[int]:
    """For each accepted chromosome (evaluation indices ``evaluations``, the initial one first,
    and their ``scores``), the evaluation at which the score last rose, up to it: an accepted
    tie does not end a stall. The initial chromosome counts as a rise (index 0), and so does
    the start of each climb (``climbs``: each entry's climb; its first entry's index is the
    count of evaluations made before it)."""
    rises, rise = [], 0
    for k, index in enumerate(evaluations):
        if k and (scores[k] > scores[k - 1] or starts_climb(climbs, k)):
            rise = index
        rises.append(rise)
    return rises


def starts_climb(climbs: Sequence[int] | None, k: int) -> bool:
    """Whether history entry ``k`` is the start of a climb (the initial chromosome again)."""
    return bool(climbs) and k > 0 and climbs[k] != climbs[k - 1]



@dataclass
class ClimbState:
    """Everything a run needs to continue: the parent and the history of accepted mutations.

    ``evaluations`` counts mutants evaluated (the initial chromosome is evaluation 0).
    ``history_*`` hold one entry per accepted chromosome, the initial one first.
    """

    parent: np.ndarray
    parent_fitness: float
    parent_index: int
    parent_score: float = 0.0  # what mutants must reach (see EvolveConfig.compare)
    parent_samples: int = 1  # replays of the parent that parent_score averages
    evaluations: int = 0
    accepted: int = 0
    history_evaluation: list[int] = field(default_factory=list)
    history_fitness: list[float] = field(default_factory=list)
    history_outcome: list[str] = field(default_factory=list)
    history_score: list[float] = field(default_factory=list)
    history_wave_activity: list[float] = field(default_factory=list)
    history_games: list[list[tuple[str, float]]] = field(default_factory=list)  # per partner:
    # each game's outcome and score (one game against one trace)
    scores: list[float] = field(default_factory=list)  # every evaluation's score, index 1 on
    # (kept by the strategies that resume by being told their history again: cma)
    history_climb: list[int] = field(default_factory=list)  # each entry's climb (restarts);
    # empty in a run of one climb
    champion: np.ndarray | None = None  # the best parent of the climbs ended so far
    champion_at: int = -1  # its entry in the history
    champion_score: float = -math.inf  # its score when its climb ended (stored, or the mean
    # of its replays) and the replays that averages
    champion_samples: int = 1

    @property
    def climb(self) -> int:
        """The climb under way (0 for the first, and in a run of one climb)."""
        return self.history_climb[-1] if self.history_climb else 0

    @property
    def version(self) -> int:
        """Which parent the run is at: it changes at every acceptance and every restart (the
        look-ahead games of an older one are thrown away)."""
        return len(self.history_evaluation) - 1

    def best(self) -> Best:
        """The run's result so far: the climb under way's parent, unless an ended climb's
        scored more (a tie keeps the earlier)."""
        here = len(self.history_evaluation) - 1
        if self.champion is not None and self.champion_score >= self.parent_score:
            return Best(self.champion, self.champion_at, self.history_evaluation[
                self.champion_at], self.history_fitness[self.champion_at],
                self.champion_score, self.champion_samples)
        return Best(self.parent, here, self.parent_index, self.parent_fitness,
                    self.parent_score, self.parent_samples)

    def restart(self, initial: np.ndarray) -> None:
        """End the climb under way (its parent kept if it is the best so far, with its score:
        the stored one, or the mean of its replays) and start the next from ``initial``,
        which is evaluation 0: its entry copies the first."""
        best = self.best()
        if best.at != self.champion_at:
            self.champion, self.champion_at = best.genes, best.at
            self.champion_score, self.champion_samples = best.score, best.samples
        if not self.history_climb:
            self.history_climb = [0] * len(self.history_evaluation)
        climb = self.climb + 1
        self.history_evaluation.append(self.evaluations)  # where the climb starts
        for column in (self.history_fitness, self.history_outcome, self.history_score,
                       self.history_wave_activity, self.history_games):
            column.append(column[0])
        self.history_climb.append(climb)
        self.parent, self.parent_index = initial.copy(), 0
        self.parent_fitness, self.parent_score = self.history_fitness[0], self.history_score[0]
        self.parent_samples = 1

    @classmethod
    def start(cls, initial: np.ndarray, first: Evaluation, cfg: EvolveConfig) -> ClimbState:
        state = cls(parent=initial.copy(), parent_fitness=first.fitness, parent_index=0)
        state.keep(0, first, cfg)
        state.parent_score = state.history_score[0]
        return state

    def accept(self, candidate: Candidate, evaluation: Evaluation, score: float,
               cfg: EvolveConfig) -> None:
        """``candidate`` (which scored ``score``) is the new parent."""
        self.parent = candidate.genes
        self.parent_fitness = evaluation.fitness
        self.parent_score, self.parent_samples = score, 1
        self.parent_index = candidate.index
        self.accepted += 1
        self.keep(candidate.index, evaluation, cfg)

    def keep(self, index: int, evaluation: Evaluation, cfg: EvolveConfig) -> None:
        """Add accepted evaluation ``index`` to the history."""
        self.history_evaluation.append(index)
        self.history_fitness.append(evaluation.fitness)
        self.history_outcome.append(evaluation.outcome or "")
        self.history_score.append(evaluation.score(cfg))
        self.history_wave_activity.append(evaluation.wave_activity)
        games = evaluation.games or (evaluation,)
        self.history_games.append([(g.outcome or "", g.score(cfg)) for g in games])
        if self.history_climb:
            self.history_climb.append(self.climb)


@dataclass(frozen=True)
class Best:
    """A run's best chromosome: its genes, its entry in the history (``at``), its evaluation
    index, fitness (m), the score it is ranked by, and the replays that score averages."""

    genes: np.ndarray
    at: int
    index: int
    fitness: float
    score: float
    samples: int


@dataclass(frozen=True)
class Candidate:
    """A chromosome to evaluate: a mutant (its evaluation index) or ("mean") the parent
    replayed beside its generation (``parent`` set, the index of the generation's first)."""

    index: int
    genes: np.ndarray
    noise: int  # the noise stream it runs with
    parent: bool = False
    version: int = 0  # the parent it was asked from: the run's count of accepted mutations


class Strategy(Protocol):
    """What the run loop drives: ask a generation of candidates, tell it their results (True
    when the parent changed). :class:`HillClimber` and :class:`anc_cli.evolve.cmaes.CMAStrategy`
    are one."""

    cfg: EvolveConfig
    state: ClimbState
    lookahead: bool  # whether generations may be asked ahead of the results of the last

    def ask(self, ahead: int = 0) -> list[Candidate]: ...

    def tell(self, candidates: list[Candidate], results: list[Evaluation]) -> bool: ...


class HillClimber:
    """(1 + lambda) mutation-selection with ask/tell over a :class:`ClimbState`."""

    lookahead = True  # a guess of the next generation holds while the parent is kept

    def __init__(self, cfg: EvolveConfig, state: ClimbState, seed: int,
                 widths: np.ndarray, grows: np.ndarray | None = None,
                 initial: np.ndarray | None = None, most: float | None = None) -> None:
        """``widths``: each gene's half-width (:meth:`EvolveConfig.widths`); ``grows``: the
        genes whose step widens while the climber stalls (:meth:`EvolveConfig.grows`);
        ``initial``: where each climb starts (needed when the run restarts); ``most``: the
        most any chromosome can score, m (a run ``until_unbeatable``): with the parent
        replayed, a parent whose replays average it is kept, since a mutant can only tie it,
        and its replays then confirm it (:class:`anc_cli.evolve.stop.StopRule`) or bring it
        down, where a tie accepted would start its mean again from one draw."""
        if widths.shape != state.parent.shape:
            raise ValueError(f"mutation widths of shape {widths.shape} for a chromosome of "
                             f"shape {state.parent.shape}")
        if cfg.restarts and initial is None:
            raise ValueError("a run that restarts needs its initial chromosome")
        self.cfg, self.state, self.seed, self.widths = cfg, state, seed, widths
        self.grows, self.initial, self.most = grows, initial, most

    def ask(self, ahead: int = 0) -> list[Candidate]:
        """Generation ``ahead`` after the current one, from the current parent: its mutants,
        then ("mean") the parent itself with the same noise."""
        cfg, parent, version = self.cfg, self.state.parent, self.state.version
        first = self.state.evaluations + 1 + ahead * cfg.children
        rise = self._rise()
        batch = [Candidate(i, parent + mutation(step_of(self.widths, self.grows, cfg, i, rise),
                                                cfg, self.seed, i),
                           noise_index(i, cfg), version=version)
                 for i in range(first, first + cfg.children)]
        if cfg.replays_parent:
            batch.append(Candidate(first, parent, first, parent=True, version=version))
        return batch

    def tell(self, candidates: list[Candidate], results: list[Evaluation]) -> bool:
        """Take one generation's results (in candidate order); True if the parent changed."""
        state = self.state
        replayed = [r for c, r in zip(candidates, results, strict=True) if c.parent]
        state.parent_score, state.parent_samples = replayed_score(
            state.parent_score, state.parent_samples, replayed, self.cfg)
        bar = generation_bar(state.parent_score, replayed, self.cfg)
        if replayed:
            kept = [k for k, c in enumerate(candidates) if not c.parent]
            candidates, results = [candidates[k] for k in kept], [results[k] for k in kept]
        best = max(range(len(results)), key=lambda k: (results[k].score(self.cfg), -k))
        state.evaluations += len(results)
        score = results[best].score(self.cfg)
        held = self.cfg.replays_parent and at_most(state.parent_score, self.most, True)
        changed = score >= bar and not held
        if changed:
            state.accept(candidates[best], results[best], score, self.cfg)
        if self.cfg.restarts and self._climb_over():
            assert self.initial is not None
            state.restart(self.initial)
            return True
        return changed

    def _rise(self) -> int:
        """The evaluation at which the climb under way's score last rose (or it began)."""
        state = self.state
        return last_rises(state.history_evaluation, state.history_score,
                          state.history_climb)[-1]

    def _climb_over(self) -> bool:
        """Whether the climb under way ends here: stalled ``restart_after`` mutants, its
        parent still winning no game after ``restart_unwon``, or run ``climb_length`` (a
        climb's length counts from the evaluations made before it)."""
        cfg, state = self.cfg, self.state
        began = state.history_evaluation[state.history_climb.index(state.climb)] \
            if state.history_climb else 0
        run = state.evaluations - began
        stalled = cfg.restart_after and state.evaluations - self._rise() >= cfg.restart_after
        unwon = cfg.restart_unwon and run >= cfg.restart_unwon and \
            not any(outcome == WON for outcome, _ in state.history_games[-1])
        return bool(stalled or unwon or (cfg.climb_length and run >= cfg.climb_length))


def chromosome_at(initial: np.ndarray, accepted_indices: list[int], cfg: EvolveConfig,
                  seed: int, widths: np.ndarray, grows: np.ndarray | None = None,
                  scores: Sequence[float] | None = None,
                  climbs: Sequence[int] | None = None) -> np.ndarray:
    """The chromosome after the accepted mutations ``accepted_indices`` (in order), rebuilt
    exactly from the seed: the history needs no stored genes. With a growing step
    (``cfg.touch_patience``, ``cfg.w3_patience``) each mutation's width depends on when the
    score last rose, so ``scores`` (the history's, the initial chromosome's first) must be
    given. In a run that restarts, ``climbs`` (each entry's climb, the initial chromosome's
    first) marks the entries that start a climb again from ``initial``."""
    if cfg.widens and grows is not None and scores is None:
        raise ValueError("a run whose steps grow (touch_patience, w3_patience) is rebuilt "
                         "from its scores too")
    entries = [0, *accepted_indices]
    rises = (last_rises(entries, scores, climbs) if scores is not None
             else [0] * len(entries))
    genes = initial.copy()
    for k, index in enumerate(accepted_indices, start=1):  # rises[k - 1]: its parent's
        if starts_climb(climbs, k):
            genes = initial.copy()
            continue
        genes = genes + mutation(step_of(widths, grows, cfg, index, rises[k - 1]), cfg, seed,
                                 index)
    return genes
