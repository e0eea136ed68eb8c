"""Running a climber: evaluators (in-process or a pool of worker processes) and the run loop.

:func:`run` drives a climber with an evaluator, one generation told at a time, in order, with
the stop rules checked after each: the serial run. With a pool it keeps the next generations in
flight as well (as if the parent were kept, :func:`depth` of them), so no worker waits for the
slowest game of a generation; once a mutant is accepted, the generations in flight were made
from the old parent and are thrown away, and the next ones are asked again. So the result does
not depend on the number of workers. Against several partners each candidate's games are tasks
of their own, pooled when the generation's results are asked for. Against one partner a
mutant's game is raced within itself (:class:`anc_cli.evolve.race.GameCeiling`): a worker
stops it once the bar the driver has posted for it is out of its reach. In-process, with the
parent replayed, a mutant is first followed along the recorded replay
(:mod:`anc_cli.evolve.follow`), and played only if its commands differ from the replay's.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from anc_cli.evolve.climber import Candidate, ClimbState, Strategy
from anc_cli.evolve.fitness import Evaluation, Problem, pooled, raced_out
from anc_cli.evolve.follow import Recording, follow, record_game
from anc_cli.evolve.race import GameCeiling, GameRace, Race, game_ceiling, race_ceilings
from anc_cli.evolve.stop import StopRule
from anc_cli.evolve.worker import (
    CEILING_FIELDS,
    RACED_RING,
    Bars,
    GameWatch,
    RacedOutGame,
    _evaluate_in_worker,
    _init_worker,
    play_candidate,
    race_key,
)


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

    def __init__(self, problem: Problem, workers: int = 1, follow: bool = True) -> None:
        """``follow``: in-process, a mutant is first followed along its parent's replay
        (:mod:`anc_cli.evolve.follow`), where the generation has one and one partner; the
        run is the same either way."""
        self.problem, self.workers, self.follow = problem, max(1, workers), follow
        self.discarded = 0  # generations guessed ahead, thrown away at an acceptance
        self.skipped = 0  # games not played to their end: their mutant was raced out
        self.followed = 0  # mutants whose game was their parent's replay's: not played
        self._pool: Executor | None = None
        self._version = None  # the parent the run is at, shared with the workers
        self._out = None  # the mutants raced out lately (race_key), shared with the workers
        self._bars = None  # the in-game race: the ceiling and each mutant's bar, shared
        if self.workers > 1:
            context = multiprocessing.get_context()
            self._version = context.Value("q", 0, lock=False)
            self._out = context.Array("q", [-1] * RACED_RING, lock=False)
            self._bars = Bars(context.Array("d", RACED_RING, lock=False),
                              context.Array("q", [-1] * RACED_RING, lock=False),
                              context.Array("d", CEILING_FIELDS, lock=False))
            self._pool = ProcessPoolExecutor(self.workers, mp_context=context,
                                             initializer=_init_worker,
                                             initargs=(problem, self._version, self._out,
                                                       self._bars, os.getpid()))

    def race_within_games(self, ceiling: GameCeiling | None) -> None:
        """Have the workers stop a mutant's game against the one partner once its posted bar
        is above ``ceiling`` (None: play every game to its end)."""
        if self._bars is not None:
            self._bars.set_ceiling(ceiling)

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
            return Running(self.problem, candidates, None, follow=self.follow)
        partners = range(self.problem.partners)
        return Running(self.problem, candidates,
                       [self._pool.submit(_evaluate_in_worker, c, k)
                        for c in candidates for k in partners], self.abandon,
                       self._bars.post if self._bars is not None else None)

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
                 abandon: Callable[[Candidate], None] | None = None,
                 post: Callable[[Candidate, float], None] | None = None,
                 follow: bool = False) -> None:
        self.problem, self.candidates, self.futures = problem, candidates, futures
        self.abandon = abandon  # tells the workers a candidate's games are not wanted
        self.post = post  # tells the workers a mutant's bar (its game raced within itself)
        self.follow = follow  # (in-process) mutants followed along the parent's replay
        self.skipped = 0  # games not played to their end: their mutant was raced out
        self.followed = 0  # mutants whose game was the replay's (anc_cli.evolve.follow)

    def post_bar(self, bar: float) -> None:
        """Tell the workers every mutant's bar is ``bar`` (in-process: nothing to tell)."""
        if self.post is not None:
            for candidate in self.candidates:
                if not candidate.parent:
                    self.post(candidate, bar)

    def results(self, race: Race | None = None,
                game: GameRace | None = None) -> list[Evaluation]:
        """Every candidate's evaluation, in candidate order. With ``race``, a mutant's games
        stop once it cannot reach the bar (:mod:`anc_cli.evolve.race`): it is raced out;
        with ``game`` (one partner), a mutant's game stops once its ceiling is below the bar,
        which with the parent replayed is known once the replay has ended."""
        partners = self.problem.partners
        if self.futures is None:
            return self._played(race, game)
        if game is not None and game.cfg.replays_parent:  # (stored: posted at submission)
            self.post_bar(game.bar(self._replays()))
        games = self._games(race)
        self.skipped += sum(g is not None and g.raced_out for g in games)
        return [self._pooled(games[start:start + partners])
                for start in range(0, len(games), partners)]

    def _replays(self) -> list[Evaluation]:
        """(One partner, on workers) the generation's replays of its parent, waited for."""
        replays = [f.result() for c, f in zip(self.candidates, self.futures, strict=True)
                   if c.parent]
        if any(r is None for r in replays):
            raise RuntimeError("a replay still wanted was abandoned")  # a bug, never bad input
        return replays

    def _played(self, race: Race | None, game: GameRace | None) -> list[Evaluation]:
        """In-process: the parent's replays first (they make the bar, and with ``follow`` are
        recorded), then the mutants."""
        following = self.follow and self.problem.partners == 1
        if game is None and not following:
            return [self._play(c, race) for c in self.candidates]
        parents = [k for k, c in enumerate(self.candidates) if c.parent]
        recordings = {k: record_game(self.problem, self.candidates[k]) for k in parents} \
            if following else {}
        replays = {k: recordings[k].evaluation if following else
                   self._play(self.candidates[k], None) for k in parents}
        bar = None if game is None else game.bar(list(replays.values()))
        recording = next(iter(recordings.values()), None)  # (a generation replays it once)
        return [replays[k] if k in replays else self._mutant(c, race, game, bar, recording)
                for k, c in enumerate(self.candidates)]

    def _mutant(self, candidate: Candidate, race: Race | None, game: GameRace | None,
                bar: float | None, recording: Recording | None) -> Evaluation:
        """In-process: a mutant's evaluation, followed along the generation's recorded replay
        where it can be, else played (raced within its game against ``bar``, if given)."""
        if recording is not None and recording.noise == candidate.noise:
            watch = None if game is None else GameWatch(game.ceiling, lambda: bar)
            try:
                followed = follow(self.problem, candidate, recording, watch)
            except RacedOutGame as out:
                self.skipped += 1
                self.followed += 1
                return out.evaluation(candidate)
            if followed is not None:
                self.followed += 1
                return followed
        if game is None:
            return self._play(candidate, race)
        return self._play_raced(candidate, game.ceiling, bar)

    def _play_raced(self, candidate: Candidate, ceiling: GameCeiling, bar: float) -> Evaluation:
        """In-process: a mutant's one game, stopped once ``bar`` is out of its reach."""
        watch = GameWatch(ceiling, lambda: bar)
        try:
            return play_candidate(self.problem, candidate, 0, watch)
        except RacedOutGame as out:
            self.skipped += 1
            return out.evaluation(candidate)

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
    ceiling = game_ceiling(evaluator.problem, climber.cfg) if race else None
    evaluator.race_within_games(ceiling)
    evaluator.supersede(climber.state.version)  # a resumed run starts at its own parent
    try:
        while not (reasons := stop.reasons(climber.state, time.monotonic() - began,
                                           replays_parent)):
            while len(flight) < min(ahead, _generations_left(climber, stop)):
                flight.append(evaluator.submit(climber.ask(len(flight))))
                if ceiling is not None and not replays_parent:  # the bar is known now
                    flight[-1].post_bar(climber.state.parent_score)
            generation = flight.popleft()
            bar = None if ceilings is None else \
                Race(climber.state.parent_score, ceilings, climber.cfg)
            state = climber.state
            game = None if ceiling is None else \
                GameRace(ceiling, state.parent_score, state.parent_samples, climber.cfg)
            results = generation.results(bar, game)
            evaluator.skipped += generation.skipped
            evaluator.followed += generation.followed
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
