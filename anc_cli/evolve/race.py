"""Racing a mutant's games against the bar: stop playing a mutant that can no longer be kept.

Against several partners a mutant plays one game a partner, and the (1+λ) climber keeps it
only if its pooled score reaches the parent's (:meth:`HillClimber.tell`). Most mutants of a
good parent lose some game; once the games played so far, with every game still to play at
the most it could score (its *ceiling*), pool below the bar, no game left can save the
mutant, and the rest are not played (racing, as in F-Race or irace's early elimination).

This changes nothing a run keeps: a raced-out mutant is one the climber would have rejected,
and a run keeps the results of the chromosomes it accepts, never of those it rejects. It is
exact, not a heuristic, because every pool score (the mean, the worst, the lower quartile)
never decreases when one of its games scores more: the pool with the ceilings is at least the
pool of any games the mutant could play. In floating point the mean and the worst are
monotone too (IEEE rounding is, and numpy sums a given length in a given order); the
quartile's interpolation may be off by a few units in the last place, which
:data:`MARGIN_M` covers. It is taken only where a ceiling is
certain: a won game scored at the gap's exit (``win_height="exit"``, a height no game still in
play exceeds), against a parent's stored score (``compare="stored"``: with ``"mean"`` the bar
moves with the parent's replay in the same generation).

Against one partner there is one game a mutant, and the race is within it
(:class:`GameCeiling`): a game in play can score at most the exit's rise plus the effort
saving of bending no more from now on, and what it has bent since the release is spent. On
either effort basis (``EvolveConfig.effort_basis``): at its rate, a game's mean bending times
the trace's time after the release is at least what it has bent so far. Once
that is below the bar the game is stopped where it stands. The bar is the parent's stored
score, known when the game starts, or (``compare="mean"``) the mean of the parent's replays
with this generation's, known once that replay has ended (:class:`GameRace`), or
(``compare="paired"``) that replay's score itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from anc_cli.evolve.climber import generation_bar, replayed_score
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.fitness import (
    Evaluation,
    Problem,
    bend_allowed,
    pool_score,
    to_resolution,
)
from anc_cli.sim.game import exit_height
from anc_cli.sim.trace import Trace

SLACK_M = 0.05  # m above the exit that a game still in play is allowed for: the joints of a
# straight robot stretch by far less under load (its top is then a hair above robot_height)
MARGIN_M = 1e-9  # a mutant is raced out only this far below the bar, m: some 10^7 units in
# the last place of a score of about 1 m, far more than any rounding of the pool


def score_ceiling(trace: Trace, cfg: EvolveConfig) -> float:
    """The most one game against ``trace`` can score under ``cfg``, m (``win_height="exit"``):
    the exit's height above the release (a won game's height; no game in play has its ball
    higher, :data:`SLACK_M` allowed), half a ``resolution`` step for the rounding, and the
    effort saving of a win that did not bend at all from the release to the trace's end (and
    half an ``effort_resolution`` step)."""
    exit_rise, most_s = _exit_rise_and_most_bend(trace)
    return exit_rise + SLACK_M + cfg.resolution / 2.0 + cfg.effort_cost * most_s + \
        cfg.effort_resolution / 2.0


def _exit_rise_and_most_bend(trace: Trace) -> tuple[float, float]:
    """The gap's exit above the ball's start, m, and the bend-seconds the trace allows after
    its release (:func:`anc_cli.evolve.fitness.bend_allowed`, as a game is scored)."""
    return exit_height(trace.world) - trace.ball_start[1], bend_allowed(trace, trace.release_tick)


def most_score(problem: Problem, cfg: EvolveConfig) -> float | None:
    """The most any chromosome can score against ``problem``'s partners under ``cfg``, m
    (``win_height="exit"`` and no ``effort_clock``; None otherwise, where a win's height, or
    with the clock its time, has no bound that a game is known to reach): each game won with
    no bending from the release to the trace's end (the exit's rise and all the saving the
    trace allows, each to its resolution), or, where more, what a game still in play could
    hold (the exit's rise with :data:`SLACK_M`), pooled as selection pools them. A robot that
    stands straight while its partner lifts the ball out scores it exactly
    (:class:`anc_cli.evolve.stop.StopRule`'s ``until_unbeatable``)."""
    if cfg.win_height != "exit" or cfg.effort_clock:
        return None
    bounds = []
    for trace in problem.traces:
        exit_rise, most_s = _exit_rise_and_most_bend(trace)
        won = to_resolution(exit_rise, cfg.resolution) + \
            to_resolution(cfg.effort_cost * most_s, cfg.effort_resolution)
        bounds.append(max(won, to_resolution(exit_rise + SLACK_M, cfg.resolution)))
    return pool_score(bounds, cfg.pool_score)


def raceable(problem: Problem, cfg: EvolveConfig) -> bool:
    """Whether this run's mutants may be raced: several partners, a climber comparing to
    the parent's stored score, wins scored at the exit."""
    return (problem.partners > 1 and cfg.strategy == "hill" and cfg.compare == "stored"
            and cfg.win_height == "exit")


def race_ceilings(problem: Problem, cfg: EvolveConfig) -> tuple[float, ...] | None:
    """Each partner's :func:`score_ceiling`, worked out once a run (only the bar changes
    between generations); None where racing is not exact (:func:`raceable`)."""
    if not raceable(problem, cfg):
        return None
    return tuple(score_ceiling(t, cfg) for t in problem.traces)


@dataclass(frozen=True)
class Race:
    """One generation's bar (the parent's score), each partner's ceiling and the scoring."""

    bar: float
    ceilings: tuple[float, ...]
    cfg: EvolveConfig

    def lost(self, games: Sequence[Evaluation | None]) -> bool:
        """Whether a mutant with these games (one entry a partner, None for a game not played
        yet) pools below the bar even if every game left scores its ceiling."""
        best = [c if g is None else g.score(self.cfg)
                for g, c in zip(games, self.ceilings, strict=True)]
        return pool_score(best, self.cfg.pool_score) < self.bar - MARGIN_M


@dataclass(frozen=True)
class GameCeiling:
    """What a game in play against a run's one trace can still score, m. Won, it scores the
    exit's rise to the resolution (``won``, the same for every win, with half an
    ``effort_resolution`` step for the saving's rounding) and the effort saving of
    bending no more from now on: ``effort_cost`` m a bend-second of the ``most_s`` the trace
    allows, less those spent (mean |u - 0.5| each tick after the release, times ``dt`` s),
    and less the ``clock``'s price (``EvolveConfig.effort_clock`` bend-seconds a second) of
    the time already played after the release, which a win's own time is at least; not won,
    at most the exit's rise with :data:`SLACK_M` and half a resolution step (``held``)."""

    won: float
    held: float
    effort_cost: float
    most_s: float
    dt: float
    clock: float = 0.0

    def at(self, spent_s: float, played_s: float = 0.0) -> float:
        """The ceiling once ``spent_s`` bend-seconds have been spent in ``played_s`` s after
        the release (both only grow)."""
        return max(self.won + self.effort_cost * (self.most_s - spent_s - self.clock * played_s),
                   self.held)

    def lost(self, spent_s: float, bar: float, played_s: float = 0.0) -> bool:
        """Whether a game that has spent ``spent_s`` bend-seconds in ``played_s`` s after the
        release can no longer reach ``bar``."""
        return self.at(spent_s, played_s) < bar - MARGIN_M


def game_ceiling(problem: Problem, cfg: EvolveConfig) -> GameCeiling | None:
    """The in-game ceiling of a run against one trace with wins at the exit (hill climber,
    either compare); None where the race is not exact or not within a game."""
    if problem.partners != 1 or cfg.strategy != "hill" or cfg.win_height != "exit":
        return None
    trace = problem.trace
    exit_rise, most_s = _exit_rise_and_most_bend(trace)
    return GameCeiling(to_resolution(exit_rise, cfg.resolution) + cfg.effort_resolution / 2.0,
                       exit_rise + SLACK_M + cfg.resolution / 2.0, cfg.effort_cost, most_s,
                       trace.world.control_dt, cfg.effort_clock)


@dataclass(frozen=True)
class GameRace:
    """One generation's in-game race: the ceiling, and the parent's score and replays before
    the generation (its bar is that score, or with the parent replayed the mean with the
    generation's replays, as :meth:`anc_cli.evolve.climber.HillClimber.tell` makes it)."""

    ceiling: GameCeiling
    score: float
    samples: int
    cfg: EvolveConfig

    def bar(self, replays: Sequence[Evaluation]) -> float:
        """The score a mutant of this generation must reach, given its parent's replays (as
        :meth:`anc_cli.evolve.climber.HillClimber.tell` makes it, the same arithmetic)."""
        score, _ = replayed_score(self.score, self.samples, replays, self.cfg)
        return generation_bar(score, replays, self.cfg)
