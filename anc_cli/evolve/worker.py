"""A run's worker processes: what each keeps (the problem), what it shares with the driver
(:mod:`anc_cli.evolve.driver`) in memory (the run's parent version, the mutants raced out,
the bars of the races within games) and the game it plays for it.

A worker looks at the run every :data:`CHECK_EVERY` ticks of a game and abandons a game whose
parent was replaced or whose mutant was raced out; against one partner it also races the
game within itself (:class:`GameWatch`). Workers die with the process that started them
(:func:`die_with`).
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import os
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from anc_cli.evolve.climber import Candidate
from anc_cli.evolve.fitness import Evaluation, Problem, evaluate_game
from anc_cli.evolve.race import GameCeiling

CHECK_EVERY = 30  # ticks between a worker's looks at the run's parent (0.5 s of game time)
RACED_RING = 256  # slots for the mutants raced out lately (more than are ever in flight)
_WORKER_PROBLEM: Problem | None = None
_WORKER_VERSION = None  # the run's parent version, shared with the driver
_WORKER_OUT = None  # the mutants raced out lately, shared with the driver
_WORKER_BARS: Bars | None = None  # the mutants' bars, shared with the driver
CEILING_FIELDS = 1 + len(dataclasses.fields(GameCeiling))  # on, and the ceiling's fields


class RacedOutGame(Exception):
    """A mutant's game against the one partner can no longer reach its bar."""

    def __init__(self, ticks: int) -> None:
        super().__init__(ticks)
        self.ticks = ticks

    def evaluation(self, candidate: Candidate) -> Evaluation:
        """The raced-out evaluation: no fitness, below every bar, ``ticks`` played."""
        return Evaluation(index=candidate.index, fitness=math.nan, outcome=None,
                          ticks=self.ticks, rise=math.nan, raced_out=True)


class GameWatch:
    """Watches a mutant's game against one partner (an ``on_tick``): adds up the bending spent
    since the release, mean |u - 0.5| a tick times its length (s), as the game's own wave
    activity counts it, and the time played since then (as the game's score counts it,
    (tick - release tick) x dt s, where a win's time only grows), and stops the game once
    ``bar()`` (None while it is not known) is above its ceiling. It looks every tick from the
    release on (before it nothing is spent): Python floats, since numpy's per-call cost on 16
    commands is several times the sum's."""

    def __init__(self, ceiling: GameCeiling, bar: Callable[[], float | None]) -> None:
        self.ceiling, self.bar, self.spent_s = ceiling, bar, 0.0

    def __call__(self, world, outputs, action) -> None:
        if not world.released:
            return
        commands = outputs.tolist()
        self.spent_s += sum(abs(u - 0.5) for u in commands) / len(commands) * self.ceiling.dt
        bar = self.bar()
        if bar is not None and self.ceiling.lost(
                self.spent_s, bar, (world.tick - world.release_tick) * self.ceiling.dt):
            raise RacedOutGame(world.tick)


@dataclass
class Bars:
    """What the driver tells the workers of the in-game race, in shared memory: the ceiling
    (``ceiling``: on, then :class:`GameCeiling`'s fields; on = 0 for no race) and a ring of
    mutants' bars, each with its mutant's :func:`race_key` (written after the bar, read
    before it)."""

    bars: Any
    keys: Any
    ceiling: Any

    def set_ceiling(self, ceiling: GameCeiling | None) -> None:
        values = (0.0,) * CEILING_FIELDS if ceiling is None else \
            (1.0, *dataclasses.astuple(ceiling))
        self.ceiling[:] = values

    def game_ceiling(self) -> GameCeiling | None:
        on, *values = self.ceiling[:]
        return GameCeiling(*values) if on else None

    def post(self, candidate: Candidate, bar: float) -> None:
        slot = candidate.index % RACED_RING
        self.bars[slot] = bar
        self.keys[slot] = race_key(candidate)

    def bar_of(self, candidate: Candidate) -> float | None:
        slot = candidate.index % RACED_RING
        if self.keys[slot] != race_key(candidate):
            return None
        return self.bars[slot]


def race_key(candidate: Candidate) -> int:
    """A mutant's key among those raced out: its parent's version and its index (a guess of
    the next generation made from an older parent has the same index, not the same key)."""
    return (candidate.version << 32) | candidate.index


class Superseded(Exception):
    """The game's parent was replaced: its result is not wanted."""


def _init_worker(problem: Problem, version, out, bars: Bars, parent: int) -> None:
    """Keep the problem; leave Ctrl-C to the parent (which checkpoints and stops the pool);
    die with the parent, however it dies."""
    global _WORKER_PROBLEM, _WORKER_VERSION, _WORKER_OUT, _WORKER_BARS
    _WORKER_PROBLEM, _WORKER_VERSION, _WORKER_OUT = problem, version, out
    _WORKER_BARS = bars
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
    look-ahead game whose generation will never be told) or its mutant was raced out; a
    raced-out evaluation if its one game could no longer reach the bar posted for it. The
    watch reads, never changes, the game, so every game played to its end is the one the
    serial run plays."""
    assert _WORKER_PROBLEM is not None and _WORKER_VERSION is not None
    assert _WORKER_BARS is not None
    version, out, bars = _WORKER_VERSION, _WORKER_OUT, _WORKER_BARS
    slot, key = candidate.index % RACED_RING, race_key(candidate)
    ceiling = None if candidate.parent else bars.game_ceiling()
    watch = None if ceiling is None else GameWatch(ceiling, lambda: bars.bar_of(candidate))

    def still_wanted(world, outputs, action) -> None:
        if world.tick % CHECK_EVERY == 0 and (version.value != candidate.version
                                              or out[slot] == key):
            raise Superseded
        if watch is not None:
            watch(world, outputs, action)

    try:
        return play_candidate(_WORKER_PROBLEM, candidate, partner, still_wanted)
    except Superseded:
        return None
    except RacedOutGame as raced:
        return raced.evaluation(candidate)
