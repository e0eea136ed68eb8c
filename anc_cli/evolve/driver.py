"""Running a climber: evaluators (in-process or a pool of worker processes) and the run loop.

:func:`run` drives a climber with an evaluator, one generation told at a time, in order, with
the stop rules checked after each: the serial run. With a pool it keeps the next generations in
flight as well (as if the parent were kept, :func:`depth` of them), so no worker waits for the
slowest game of a generation; once a mutant is accepted, the generations in flight were made
from the old parent and are thrown away, and the next ones are asked again. So the result does
not depend on the number of workers. Against several partners each candidate's games are tasks
of their own, pooled when the generation's results are asked for.
"""

from __future__ import annotations

import ctypes
import dataclasses
import multiprocessing
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from anc_cli.evolve.climber import Candidate, ClimbState, StopRule, Strategy
from anc_cli.evolve.fitness import Evaluation, Problem, evaluate_game, pooled, raced_out
from anc_cli.evolve.race import Race, race_ceilings


class ClusterError(RuntimeError):
    """A Dask cluster (:mod:`anc_cli.evolve.cluster`) cannot be used: unreachable, no worker
    joined it, or a game killed every worker it was given to (one line)."""


class TlsError(ValueError):
    """TLS options for a cluster that cannot work: missing for a ``tls://`` scheduler, given
    for another, certificates that do not load, or that the scheduler refuses (one line; bad
    input, found before any game)."""


@dataclass(frozen=True)
class TlsFiles:
    """The client's side of a TLS cluster, as ``dask worker`` takes it: the cluster's CA
    (``--tls-ca-file``), this client's certificate and its private key (PEM files)."""

    ca_file: Path | None = None
    cert: Path | None = None
    key: Path | None = None

    def given(self) -> bool:
        return any(path is not None for path in (self.ca_file, self.cert, self.key))


NO_TLS = TlsFiles()  # a plain (tcp://) cluster, or TLS from Dask's own config


class ClusterLost(ClusterError):
    """The scheduler went away mid-run (the run's last checkpoint stays as it was)."""


class Evaluator:
    """Evaluates candidates in-process (``workers`` = 1) or in a pool of worker processes."""

    def __init__(self, problem: Problem, workers: int = 1) -> None:
        self.problem, self.workers = problem, max(1, workers)
        self.discarded = 0  # generations guessed ahead, thrown away at an acceptance
        self.skipped = 0  # games not played to their end: their mutant was raced out
        self._pool: Executor | None = None
        self._version = None  # the parent the run is at, shared with the workers
        self._out = None  # the mutants raced out lately (race_key), shared with the workers
        if self.workers > 1:
            context = multiprocessing.get_context()
            self._version = context.Value("q", 0, lock=False)
            self._out = context.Array("q", [-1] * RACED_RING, lock=False)
            self._pool = ProcessPoolExecutor(self.workers, mp_context=context,
                                             initializer=_init_worker,
                                             initargs=(problem, self._version, self._out,
                                                       os.getpid()))

    def supersede(self, version: int) -> None:
        """The run is at parent ``version`` now: games asked from an older one are abandoned
        where they stand (a worker checks every :data:`CHECK_EVERY` ticks). In-process, no
        game is ever started ahead, and there is nothing to abandon."""
        if self._version is not None:
            self._version.value = version

    def abandon(self, candidate: Candidate) -> None:
        """``candidate`` was raced out: its games being played are abandoned where they stand
        (a worker checks every :data:`CHECK_EVERY` ticks)."""
        if self._out is not None:
            self._out[candidate.index % RACED_RING] = race_key(candidate)

    def submit(self, candidates: list[Candidate]) -> Running:
        """Start evaluating ``candidates`` (in-process: when their results are asked for): one
        task per candidate and partner."""
        if self._pool is None:
            return Running(self.problem, candidates, None)
        partners = range(self.problem.partners)
        return Running(self.problem, candidates,
                       [self._pool.submit(_evaluate_in_worker, c, k)
                        for c in candidates for k in partners], self.abandon)

    def map(self, candidates: list[Candidate]) -> list[Evaluation]:
        """The evaluations of ``candidates``, in their order."""
        return self.submit(candidates).results()

    def close(self) -> None:
        if self._pool is not None:
            self.supersede(-1)  # no game is wanted any more
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Running:
    """One generation's games, started; :meth:`results` waits for them, in candidate order."""

    def __init__(self, problem: Problem, candidates: list[Candidate],
                 futures: list[Future] | None,
                 abandon: Callable[[Candidate], None] | None = None) -> None:
        self.problem, self.candidates, self.futures = problem, candidates, futures
        self.abandon = abandon  # tells the workers a candidate's games are not wanted
        self.skipped = 0  # games not played to their end: their mutant was raced out

    def results(self, race: Race | None = None) -> list[Evaluation]:
        """Every candidate's evaluation, in candidate order. With ``race``, a mutant's games
        stop once it cannot reach the bar (:mod:`anc_cli.evolve.race`): it is raced out."""
        partners = self.problem.partners
        if self.futures is None:
            return [self._play(c, race) for c in self.candidates]
        games = self._games(race)
        return [self._pooled(games[start:start + partners])
                for start in range(0, len(games), partners)]

    def _play(self, candidate: Candidate, race: Race | None) -> Evaluation:
        """In-process: a candidate's games one partner after another, raced."""
        partners = self.problem.partners
        games: list[Evaluation] = []
        for k in range(partners):
            games.append(play_candidate(self.problem, candidate, k))
            if race is not None and k + 1 < partners and \
                    race.lost([*games, *[None] * (partners - k - 1)]):
                self.skipped += partners - k - 1
                return raced_out(games)
        return pooled(games)

    @staticmethod
    def _pooled(games: list[Evaluation | None]) -> Evaluation:
        """One candidate's evaluation from its games (None: not played, raced out)."""
        if any(g is None for g in games):
            return raced_out([g for g in games if g is not None])
        return pooled(games)

    def _games(self, race: Race | None = None) -> list[Evaluation | None]:
        """Every started game's result, in submission order (candidate by candidate, partner
        by partner); with ``race``, None for the games of a raced-out mutant not waited for."""
        if race is not None:
            return self._raced_games(race)
        games = [f.result() for f in self.futures]
        if any(g is None for g in games):
            raise RuntimeError("a game still wanted was abandoned")  # a bug, never bad input
        return games

    def _raced_games(self, race: Race) -> list[Evaluation | None]:
        """:meth:`_games`, taking each game as it ends: once a mutant cannot reach the bar,
        its games not started are cancelled and those being played abandoned (not waited
        for)."""
        partners = self.problem.partners
        games: list[Evaluation | None] = [None] * len(self.futures)
        waiting = {future: i for i, future in enumerate(self.futures)}
        while waiting:
            done, _ = wait(waiting, return_when=FIRST_COMPLETED)
            for future in done:
                i = waiting.pop(future, None)
                if i is None:  # a game of a mutant raced out in this same pass
                    continue
                games[i] = future.result()
                if games[i] is None:
                    raise RuntimeError("a game still wanted was abandoned")  # a bug
                start = i - i % partners
                # as in _play, a mutant whose games are all played is pooled, not raced out
                left = [f for f in self.futures[start:start + partners] if f in waiting]
                if left and race.lost(games[start:start + partners]):
                    for other in left:
                        del waiting[other]
                        other.cancel()  # (a game being played is abandoned instead)
                    self.skipped += len(left)
                    if self.abandon is not None:
                        self.abandon(self.candidates[i // partners])
        return games

    def cancel(self) -> None:
        """Not wanted any more: games not started are dropped (started ones are abandoned by
        their workers once :meth:`Evaluator.supersede` has moved the run on)."""
        for future in self.futures or ():
            future.cancel()


CHECK_EVERY = 30  # ticks between a worker's looks at the run's parent (0.5 s of game time)
RACED_RING = 256  # slots for the mutants raced out lately (more than are ever in flight)
_WORKER_PROBLEM: Problem | None = None
_WORKER_VERSION = None  # the run's parent version, shared with the driver
_WORKER_OUT = None  # the mutants raced out lately, shared with the driver


def race_key(candidate: Candidate) -> int:
    """A mutant's key among those raced out: its parent's version and its index (a guess of
    the next generation made from an older parent has the same index, not the same key)."""
    return (candidate.version << 32) | candidate.index


class Superseded(Exception):
    """The game's parent was replaced: its result is not wanted."""


def _init_worker(problem: Problem, version, out, parent: int) -> None:
    """Keep the problem; leave Ctrl-C to the parent (which checkpoints and stops the pool);
    die with the parent, however it dies."""
    global _WORKER_PROBLEM, _WORKER_VERSION, _WORKER_OUT
    _WORKER_PROBLEM, _WORKER_VERSION, _WORKER_OUT = problem, version, out
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with(parent)


PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when its parent dies


def die_with(parent: int, default_sigterm: bool = True) -> None:
    """On Linux, have the kernel SIGKILL this worker when the process that started it dies:
    a parent killed with SIGKILL (the OOM killer, a batch system's walltime) runs no clean-up,
    and its workers would otherwise play on, orphaned, for ever. A parent that died before the
    request leaves this worker re-parented already: it exits at once. Elsewhere nothing.
    SIGTERM ends the worker at once (``default_sigterm``): the handler a forked worker inherits
    (the CLI's, which stops a command as Ctrl-C does) is its parent's to run."""
    if default_sigterm:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        return  # not permitted here: the worker lives as before
    if os.getppid() != parent:
        os._exit(1)


def play_candidate(problem: Problem, candidate: Candidate, partner: int,
                   on_tick=None) -> Evaluation:
    """A candidate's game with ``partner``, under its noise, labelled with its own index."""
    game = evaluate_game(problem, candidate.genes, candidate.noise, partner, on_tick)
    return dataclasses.replace(game, index=candidate.index)


def _evaluate_in_worker(candidate: Candidate, partner: int) -> Evaluation | None:
    """The evaluation, or None if the run moved to another parent while it played (a
    look-ahead game whose generation will never be told) or its mutant was raced out: the
    watch reads, never changes, the game, so every game played to its end is the one the
    serial run plays."""
    assert _WORKER_PROBLEM is not None and _WORKER_VERSION is not None
    version, out = _WORKER_VERSION, _WORKER_OUT
    slot, key = candidate.index % RACED_RING, race_key(candidate)

    def still_wanted(world, outputs, action) -> None:
        if world.tick % CHECK_EVERY == 0 and (version.value != candidate.version
                                              or out[slot] == key):
            raise Superseded

    try:
        return play_candidate(_WORKER_PROBLEM, candidate, partner, still_wanted)
    except Superseded:
        return None


Checkpoint = Callable[[ClimbState, float, bool], None]
"""Called as checkpoint(state, elapsed_s, done) between generations."""


def run(climber: Strategy, evaluator: Evaluator, stop: StopRule, *,
        elapsed_s: float = 0.0, checkpoint: Checkpoint | None = None,
        checkpoint_every_s: float = 5.0,
        on_generation: Callable[[ClimbState, float], None] | None = None,
        race: bool = True) -> list[str]:
    """Climb until ``stop`` fires; returns its reasons. ``elapsed_s``: time already spent (a
    resumed run). The checkpoint is written every ``checkpoint_every_s`` and at the end.
    ``race``: mutants that can no longer be kept play no more games, where that is exact
    (:mod:`anc_cli.evolve.race`); the run is the same either way."""
    began = time.monotonic() - elapsed_s
    last_checkpoint = time.monotonic()
    replays_parent = climber.cfg.replays_parent
    ahead = depth(evaluator.workers,
                  (climber.cfg.children + replays_parent) * evaluator.problem.partners)
    if not climber.lookahead:  # (cma) each generation is made from the last one's scores
        ahead = 1
    flight: deque[Running] = deque()  # generations 0, 1, ... after the current one, started
    ceilings = race_ceilings(evaluator.problem, climber.cfg) if race else None
    evaluator.supersede(climber.state.version)  # a resumed run starts at its own parent
    try:
        while not (reasons := stop.reasons(climber.state, time.monotonic() - began,
                                           replays_parent)):
            while len(flight) < min(ahead, _generations_left(climber, stop)):
                flight.append(evaluator.submit(climber.ask(len(flight))))
            generation = flight.popleft()
            bar = None if ceilings is None else \
                Race(climber.state.parent_score, ceilings, climber.cfg)
            results = generation.results(bar)
            evaluator.skipped += generation.skipped
            if climber.tell(generation.candidates, results):
                evaluator.supersede(climber.state.version)
                evaluator.discarded += len(flight)
                _drop(flight)  # made from the old parent
            if on_generation is not None:
                on_generation(climber.state, time.monotonic() - began)
            if checkpoint is not None and \
                    time.monotonic() - last_checkpoint >= checkpoint_every_s:
                checkpoint(climber.state, time.monotonic() - began, False)
                last_checkpoint = time.monotonic()
    finally:
        _drop(flight)
    if checkpoint is not None:
        checkpoint(climber.state, time.monotonic() - began, True)
    return reasons


def depth(workers: int, games: int) -> int:
    """Generations kept in flight: one for a single worker (nothing is guessed); else enough
    that every worker has a game, and one more, so that a worker whose game of the oldest
    generation ended early starts a game of the next rather than waiting for the slowest. A
    guess made from a parent that is then replaced is abandoned within ``CHECK_EVERY`` ticks,
    so it costs a worker's idle time and little more."""
    return 1 if workers <= 1 else -(-workers // games) + 1


def _drop(flight: deque[Running]) -> None:
    while flight:
        flight.popleft().cancel()


def _generations_left(climber: Strategy, stop: StopRule) -> int:
    """No more generations than an evaluations budget leaves (so runs stop at the same place);
    at least one."""
    if stop.evaluations is None:
        return 1 << 30
    left = stop.evaluations - climber.state.evaluations
    return max(1, -(-left // climber.cfg.children))
