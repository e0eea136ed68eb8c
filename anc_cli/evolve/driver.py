"""Running a climber: evaluators (in-process or a pool of worker processes) and the run loop.

:func:`run` drives a climber with an evaluator. With more workers than one generation's games
it evaluates the next generations speculatively, as if the parent were kept; once a mutant is
accepted, the speculative ones made from the old parent are thrown away and asked again, so the
result is the serial one.
"""

from __future__ import annotations

import dataclasses
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor

from anc_cli.evolve.climber import Candidate, ClimbState, HillClimber, StopRule
from anc_cli.evolve.fitness import Evaluation, Problem, evaluate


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
