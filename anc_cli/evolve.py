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
generation's mutants), so a parent that won by a lucky draw is found out.

Randomness is indexed, never carried: evaluation i (0 is the initial chromosome, mutants count
from 1) draws its mutation from the stream (seed, "mutation", i) and its neuron noise from
(seed, "noise", :func:`noise_index` (i)): i itself, or with ``"mean"`` its generation's first
index. So a run depends on nothing but its seed and its inputs: not on the number
of workers, not on where it was stopped and resumed, and any evaluation can be replayed exactly
from its index.

:func:`run` drives a climber with an evaluator (in-process, or a process pool with
``--workers N``). With more workers than children it evaluates the next generations
speculatively, as if the parent were kept; once a mutant is accepted, the speculative ones made
from the old parent are thrown away and asked again, so the result is the serial one.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from anc_cli.config import ControllerConfig
from anc_cli.controller import Brain, NeuralController
from anc_cli.episode import EpisodeResult
from anc_cli.genome import INITIATOR, GeneLayout
from anc_cli.replay import replay
from anc_cli.traces import Trace
from anc_cli.world.game import WON, exit_height

STREAMS = {"initial": 1, "mutation": 2, "noise": 3, "fresh": 4}
COMPARES = ("mean", "stored")
SELECTIONS = ("rise", "fitness")
WIN_HEIGHTS = ("ball", "exit")
MAX_BEND = 0.5  # the most wave activity a robot can have: every |u - 0.5| at its limit


def stream(seed: int, name: str, index: int = 0) -> np.random.Generator:
    """The random stream ``name`` of evaluation ``index`` in a run of ``seed``."""
    key = (STREAMS[name], index)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


@dataclass(frozen=True)
class EvolveConfig:
    """The climber's constants (SPEC §6)."""

    mutation_rate: float = 0.10  # chance that a gene changes
    mutation_size: float = 0.10  # a wave gene's change is uniform in +- this
    w3_mutation_size: float = 0.50  # a W3 (or initiator) gene's change is uniform in +- this
    children: int = 1  # mutants per generation (lambda)
    selection: str = "rise"  # compare by "rise" (h_f - h_i) or by "fitness" (rise clipped at 0)
    resolution: float = 0.0  # heights are compared to this, m (0: to the last bit)
    compare: str = "stored"  # "stored": the score the parent got when it was accepted (the
    # paper's rule, blind to a lucky draw); "mean": each generation replays the parent too
    # (same noise as its mutants) and the mutants must reach the mean of all its replays
    win_height: str = "ball"  # a won game's h_f: the "ball" centre at that tick, or the gap's
    # "exit" (the straight robot's top plus the radius), which no tick of flight adds to
    effort_cost: float = 0.0  # a win's gain per bend-second it did not spend, m/s (see score)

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
        if self.effort_cost < 0.0:
            raise ValueError(f"effort_cost must be >= 0, got {self.effort_cost}")
        if self.mutation_size <= 0.0 or self.w3_mutation_size <= 0.0:
            raise ValueError("mutation sizes must be positive, got "
                             f"{self.mutation_size} and {self.w3_mutation_size}")

    def widths(self, layout: GeneLayout) -> np.ndarray:
        """Each gene's mutation half-width, shape (layout.size,).

        The two blocks live on different scales. The wave genes are a pretrained fine map and
        take SPEC §6's small steps. W3 weighs the ball's position into the 3-flop against its
        neuron noise: a W3 whose every row favours *right* by 1 wins on every noise draw tried,
        and the initial rows favour a command by up to 1 either way. A held ball is a plateau
        on which the contact row drifts blindly until its command flips; steps of +-0.1 took
        thousands of mutants to cross it (README, "Where the experiments stand").

        The initiator gene, if the layout has one, is also an n-flop's input weight against
        its noise and takes W3's size. Its effect is a step: with the ball touching, state 3
        wins every cycle above a weight of about 0.1 and 6 % of them at 0 (the default mode's
        spontaneous share), and it starts at 0.2, so steps of +-0.1 must cross a plateau
        before the share moves."""
        sizes = {"w3": self.w3_mutation_size, "wave_w0": self.mutation_size,
                 INITIATOR: self.w3_mutation_size}
        return np.concatenate([np.full(block.size, sizes[block.name])
                               for block in layout.blocks])

    @property
    def replays_parent(self) -> bool:
        return self.compare == "mean"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def noise_index(index: int, cfg: EvolveConfig) -> int:
    """The noise stream evaluation ``index`` ran with: its own, or ("mean") its generation's,
    which its siblings and the replayed parent share. Evaluation 0 is the initial one."""
    if index == 0 or not cfg.replays_parent:
        return index
    return index - (index - 1) % cfg.children


def mutation(widths: np.ndarray, cfg: EvolveConfig, seed: int, index: int) -> np.ndarray:
    """The change evaluation ``index`` makes to its parent, shape of ``widths`` (each gene's
    half-width, :meth:`EvolveConfig.widths`)."""
    rng = stream(seed, "mutation", index)
    changed = rng.random(widths.size) < cfg.mutation_rate
    return np.where(changed, rng.uniform(-widths, widths), 0.0)


# ------------------------------------------------------------------ fitness
@dataclass(frozen=True)
class Problem:
    """Everything an evaluation needs (sent once to each worker)."""

    trace: Trace
    brain: Brain
    controller: ControllerConfig
    seed: int


@dataclass(frozen=True)
class Evaluation:
    """The outcome of playing one chromosome on the trace."""

    index: int
    fitness: float  # SPEC §6: the rise if positive, else 0 (m)
    outcome: str | None
    ticks: int
    rise: float  # h_f - h_i, m, unclipped (negative when the ball sank or dropped)
    wave_activity: float = 0.0  # mean |u - 0.5| from the release on (0: straight)
    bending_saved_s: float = 0.0  # bend-seconds not spent (see score), s
    exit_rise: float | None = None  # the gap's exit minus h_i, m (game.exit_height)

    def score(self, cfg: EvolveConfig) -> float:
        """What selection compares, m: the rise (or the fitness) to ``cfg.resolution``; a won
        game's height, with ``win_height="exit"``, is the gap's exit, and it gains
        ``cfg.effort_cost`` for each bend-second it did not spend.

        A held ball's height differs by micrometres from one mutant (and one noise draw) to
        the next; compared to the last bit, those differences would pass for progress, and a
        parent that held the ball a hair higher by luck would block every neutral mutant.

        The game is judged once a tick, so a won ball's centre is up to one tick of flight
        above the exit: 5.5 cm at 3.3 m/s. Measured there, a flick out of the gap outscores
        a robot that stood straight while the human lifted. "exit" scores every win at the
        exit itself, above every game still in play.

        The effort saving ranks the wins by the bending they did not spend, as Gymnasium's
        ``ctrl_cost_weight`` prices a robot's actions: ``effort_cost`` m per bend-second
        saved. A game bends mean |u - 0.5| (at most ``MAX_BEND``) each tick from the release
        to its end; it saves what it did not bend of the most the trace allows (``MAX_BEND``
        over all the trace's time after the release). So a win saves by bending less and by
        winning sooner. Without it a wave that neither helps nor spoils the lift is neutral
        and drifts. Games not won gain nothing: until the ball is out the game is to lift it
        at all, and a price on bending there taxed the search for the lift (README, "Where
        the experiments stand"). The saving is not rounded: of two wins, saving a little more
        is a little better."""
        height = self.rise if cfg.selection == "rise" else self.fitness
        won = self.outcome == WON
        if won and cfg.win_height == "exit" and self.exit_rise is not None:
            height = self.exit_rise
        if cfg.resolution > 0.0:
            height = math.floor(height / cfg.resolution + 0.5) * cfg.resolution
        if not won:
            return height
        return height + cfg.effort_cost * self.bending_saved_s


def make_controller(problem: Problem, genes: np.ndarray, index: int,
                    noise: str = "noise") -> NeuralController:
    """The controller of evaluation ``index``: this chromosome, that evaluation's noise (or,
    with ``noise="fresh"``, fresh draw ``index``)."""
    return NeuralController(problem.brain, genes, problem.trace.world, problem.controller,
                            stream(problem.seed, noise, index))


def evaluate(problem: Problem, genes: np.ndarray, index: int) -> Evaluation:
    """Replay the trace from t = 0 with this chromosome and evaluation ``index``'s noise."""
    return _played(problem, make_controller(problem, genes, index), index)


def evaluate_fresh(problem: Problem, genes: np.ndarray, draw: int) -> Evaluation:
    """Replay with fresh noise ``draw`` (0, 1, ...), from a stream no evaluation of the run
    uses: how a chromosome does when its luck is not the one it was selected with. The
    result's index is ``-1 - draw``."""
    return _played(problem, make_controller(problem, genes, draw, "fresh"), -1 - draw)


def bending_saved(trace: Trace, result: EpisodeResult) -> float:
    """Bend-seconds a game did not spend, s: ``MAX_BEND`` over the trace's time after the
    release, less its mean |u - 0.5| over its own ticks after the release times their time."""
    if result.release_tick is None:
        return 0.0
    dt = trace.world.control_dt
    most = MAX_BEND * (trace.ticks - result.release_tick) * dt
    return most - result.wave_activity * (result.ticks - result.release_tick) * dt


def _played(problem: Problem, controller: NeuralController, index: int) -> Evaluation:
    result = replay(problem.trace, controller)
    return Evaluation(index=index, fitness=result.fitness, outcome=result.outcome,
                      ticks=result.ticks, rise=result.rise, wave_activity=result.wave_activity,
                      bending_saved_s=bending_saved(problem.trace, result),
                      exit_rise=exit_height(problem.trace.world) - result.release_height)


# ------------------------------------------------------------------ the climber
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

    @classmethod
    def start(cls, initial: np.ndarray, first: Evaluation, cfg: EvolveConfig) -> ClimbState:
        score = first.score(cfg)
        return cls(parent=initial.copy(), parent_fitness=first.fitness, parent_index=0,
                   parent_score=score, history_evaluation=[0], history_fitness=[first.fitness],
                   history_outcome=[first.outcome or ""], history_score=[score],
                   history_wave_activity=[first.wave_activity])


@dataclass(frozen=True)
class Candidate:
    """A chromosome to evaluate: a mutant (its evaluation index) or ("mean") the parent
    replayed beside its generation (``parent`` set, the index of the generation's first)."""

    index: int
    genes: np.ndarray
    noise: int  # the noise stream it runs with
    parent: bool = False


class HillClimber:
    """(1 + lambda) mutation-selection with ask/tell over a :class:`ClimbState`."""

    def __init__(self, cfg: EvolveConfig, state: ClimbState, seed: int,
                 widths: np.ndarray) -> None:
        if widths.shape != state.parent.shape:
            raise ValueError(f"mutation widths of shape {widths.shape} for a chromosome of "
                             f"shape {state.parent.shape}")
        self.cfg, self.state, self.seed, self.widths = cfg, state, seed, widths

    def ask(self, ahead: int = 0) -> list[Candidate]:
        """Generation ``ahead`` after the current one, from the current parent: its mutants,
        then ("mean") the parent itself with the same noise."""
        cfg, parent = self.cfg, self.state.parent
        first = self.state.evaluations + 1 + ahead * cfg.children
        batch = [Candidate(i, parent + mutation(self.widths, cfg, self.seed, i),
                           noise_index(i, cfg)) for i in range(first, first + cfg.children)]
        if cfg.replays_parent:
            batch.append(Candidate(first, parent, first, parent=True))
        return batch

    def tell(self, candidates: list[Candidate], results: list[Evaluation]) -> bool:
        """Take one generation's results (in candidate order); True if the parent changed."""
        state = self.state
        replayed = [r for c, r in zip(candidates, results, strict=True) if c.parent]
        for again in replayed:  # ("mean") the bar: the mean of all the parent's replays so far
            n = state.parent_samples
            state.parent_score = (n * state.parent_score + again.score(self.cfg)) / (n + 1)
            state.parent_samples = n + 1
        if replayed:
            kept = [k for k, c in enumerate(candidates) if not c.parent]
            candidates, results = [candidates[k] for k in kept], [results[k] for k in kept]
        best = max(range(len(results)), key=lambda k: (results[k].score(self.cfg), -k))
        state.evaluations += len(results)
        score = results[best].score(self.cfg)
        if score < state.parent_score:
            return False
        state.parent = candidates[best].genes
        state.parent_fitness = results[best].fitness
        state.parent_score, state.parent_samples = score, 1
        state.parent_index = candidates[best].index
        state.accepted += 1
        state.history_evaluation.append(candidates[best].index)
        state.history_fitness.append(results[best].fitness)
        state.history_outcome.append(results[best].outcome or "")
        state.history_score.append(score)
        state.history_wave_activity.append(results[best].wave_activity)
        return True


def chromosome_at(initial: np.ndarray, accepted_indices: list[int], cfg: EvolveConfig,
                  seed: int, widths: np.ndarray) -> np.ndarray:
    """The chromosome after the accepted mutations ``accepted_indices`` (in order), rebuilt
    exactly from the seed: the history needs no stored genes."""
    genes = initial.copy()
    for index in accepted_indices:
        genes = genes + mutation(widths, cfg, seed, index)
    return genes


# ------------------------------------------------------------------ stopping
@dataclass(frozen=True)
class StopRule:
    """When a run ends; any rule that is set and met ends it."""

    accepted: int | None = None
    evaluations: int | None = None
    minutes: float | None = None
    target: float | None = None
    confirm: int = 3  # with the parent replayed: the target must hold over this many replays

    def reasons(self, state: ClimbState, elapsed_s: float, replays_parent: bool = False
                ) -> list[str]:
        """The rules that fired. With ``replays_parent`` the target is met when the mean of
        the parent's replays reaches it, over at least ``confirm`` replays (one lucky draw
        does not end a run); otherwise when the parent's fitness does."""
        fired = []
        if self.accepted is not None and state.accepted >= self.accepted:
            fired.append(f"accepted {state.accepted} >= {self.accepted}")
        if self.evaluations is not None and state.evaluations >= self.evaluations:
            fired.append(f"evaluations {state.evaluations} >= {self.evaluations}")
        if self.minutes is not None and elapsed_s >= 60.0 * self.minutes:
            fired.append(f"minutes {elapsed_s / 60:.2f} >= {self.minutes}")
        if self.target is not None and replays_parent:
            if state.parent_samples >= self.confirm and state.parent_score >= self.target:
                fired.append(f"mean of {state.parent_samples} replays "
                             f"{state.parent_score:.4f} >= target {self.target}")
        elif self.target is not None and state.parent_fitness >= self.target:
            fired.append(f"fitness {state.parent_fitness:.4f} >= target {self.target}")
        return fired

    def is_set(self) -> bool:
        return any(v is not None for v in (self.accepted, self.evaluations, self.minutes,
                                            self.target))


# ------------------------------------------------------------------ evaluators
class Evaluator:
    """Evaluates candidates in-process (``workers`` = 1) or in a pool of worker processes."""

    def __init__(self, problem: Problem, workers: int = 1) -> None:
        self.problem, self.workers = problem, max(1, workers)
        self._pool: Executor | None = None
        if self.workers > 1:
            self._pool = ProcessPoolExecutor(self.workers, initializer=_init_worker,
                                             initargs=(problem,))

    def map(self, candidates: list[Candidate]) -> list[Evaluation]:
        if self._pool is None:
            return [_evaluated(self.problem, c) for c in candidates]
        futures = [self._pool.submit(_evaluate_in_worker, c) for c in candidates]
        return [f.result() for f in futures]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_WORKER_PROBLEM: Problem | None = None


def _init_worker(problem: Problem) -> None:
    """Keep the problem; leave Ctrl-C to the parent (which checkpoints and stops the pool)."""
    global _WORKER_PROBLEM
    _WORKER_PROBLEM = problem
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _evaluated(problem: Problem, candidate: Candidate) -> Evaluation:
    """A candidate's evaluation, under its noise, labelled with its own index."""
    return dataclasses.replace(evaluate(problem, candidate.genes, candidate.noise),
                               index=candidate.index)


def _evaluate_in_worker(candidate: Candidate) -> Evaluation:
    assert _WORKER_PROBLEM is not None
    return _evaluated(_WORKER_PROBLEM, candidate)


# ------------------------------------------------------------------ the driver
Checkpoint = Callable[[ClimbState, float, bool], None]
"""Called as checkpoint(state, elapsed_s, done) between generations."""


def run(climber: HillClimber, evaluator: Evaluator, stop: StopRule, *,
        elapsed_s: float = 0.0, checkpoint: Checkpoint | None = None,
        checkpoint_every_s: float = 5.0,
        on_generation: Callable[[ClimbState, float], None] | None = None) -> list[str]:
    """Climb until ``stop`` fires; returns its reasons. ``elapsed_s``: time already spent (a
    resumed run). The checkpoint is written every ``checkpoint_every_s`` and at the end."""
    began = time.monotonic() - elapsed_s
    last_checkpoint = time.monotonic()
    lookahead = max(1, evaluator.workers // (climber.cfg.children + climber.cfg.replays_parent))
    replays_parent = climber.cfg.replays_parent
    while not (reasons := stop.reasons(climber.state, time.monotonic() - began,
                                       replays_parent)):
        for _ in _generations(climber, evaluator, lookahead, stop):
            if on_generation is not None:
                on_generation(climber.state, time.monotonic() - began)
        if checkpoint is not None and time.monotonic() - last_checkpoint >= checkpoint_every_s:
            checkpoint(climber.state, time.monotonic() - began, False)
            last_checkpoint = time.monotonic()
    if checkpoint is not None:
        checkpoint(climber.state, time.monotonic() - began, True)
    return reasons


def _generations(climber: HillClimber, evaluator: Evaluator, lookahead: int,
                 stop: StopRule) -> Iterator[None]:
    """Evaluate up to ``lookahead`` generations at once (as if the parent were kept), then tell
    them in order until one is accepted or a count budget is reached."""
    batches = [climber.ask(ahead) for ahead in range(_within_budget(climber, lookahead, stop))]
    results = evaluator.map([c for batch in batches for c in batch])
    at = 0
    for batch in batches:
        changed = climber.tell(batch, results[at:at + len(batch)])
        at += len(batch)
        yield
        if changed:
            return


def _within_budget(climber: HillClimber, lookahead: int, stop: StopRule) -> int:
    """No more generations than an evaluations budget leaves (so runs stop at the same place)."""
    if stop.evaluations is None:
        return lookahead
    left = stop.evaluations - climber.state.evaluations
    return max(1, min(lookahead, -(-left // climber.cfg.children)))
