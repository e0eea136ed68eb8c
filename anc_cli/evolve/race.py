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
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.fitness import MAX_BEND, Evaluation, Problem, pool_score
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
    effort saving of a win that did not bend at all from the release to the trace's end."""
    rise = exit_height(trace.world) - trace.ball_start[1] + SLACK_M + cfg.resolution / 2.0
    if trace.release_tick is None:
        return rise
    most_s = MAX_BEND * max(0, trace.ticks - trace.release_tick) * trace.world.control_dt
    return rise + cfg.effort_cost * most_s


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
