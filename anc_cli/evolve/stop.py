"""When an evolution run ends: its budget (accepted mutants, evaluations, minutes), a target
score, and a run that can only tie (:class:`StopRule`). The rule reads the climber's state and
nothing else, so a run stopped and resumed ends where an uninterrupted one does."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from anc_cli.evolve.climber import at_most

if TYPE_CHECKING:
    from anc_cli.evolve.climber import ClimbState


@dataclass(frozen=True)
class StopRule:
    """When a run ends; any rule that is set and met ends it.

    ``until_unbeatable``: the run ends once its parent scores ``most``, the most any chromosome
    can score against the run's partners (:func:`anc_cli.evolve.race.most_score`, which the
    stage fills in from the problem): no mutant can then score more, only tie, and a run that goes
    on just drifts among ties (pycma's ``ftarget``, with the target the score's own bound).
    With the parent replayed, as for ``target``, the mean of at least ``confirm`` replays must
    be the most (to :data:`anc_cli.evolve.climber.AT_MOST_M`: a running mean of equal scores
    drifts by an ulp): one draw on which a robot happened not to bend is not enough, and the
    climber keeps a parent at the most until its replays confirm it or bring it down
    (:class:`anc_cli.evolve.climber.HillClimber`'s ``most``). A run so stopped is the start
    of the run that is not, every dataset the same, where the parent is not replayed."""

    accepted: int | None = None
    evaluations: int | None = None
    minutes: float | None = None
    target: float | None = None
    confirm: int = 3  # with the parent replayed: the target must hold over this many replays
    until_unbeatable: bool = False
    most: float | None = None  # with until_unbeatable: the most a chromosome can score, m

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
        if self.until_unbeatable and self.most is not None and \
                at_most(state.parent_score, self.most, replays_parent) and \
                (not replays_parent or state.parent_samples >= self.confirm):
            confirmed = f" over {state.parent_samples} replays" if replays_parent else ""
            fired.append(f"score {state.parent_score:.5f}{confirmed} is the most any "
                         "chromosome can score")
        return fired

    def is_set(self) -> bool:
        """Whether a budget is given (``until_unbeatable`` is not: a run may never reach it)."""
        return any(v is not None for v in (self.accepted, self.evaluations, self.minutes,
                                            self.target))
