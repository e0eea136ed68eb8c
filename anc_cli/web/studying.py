"""A participant's way through a study (:mod:`anc_cli.store.study`), one connection long:
registered at their first game (an id and a number from the server, the conditions in their
counterbalanced order), then each condition's games in turn, each recorded once saved."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anc_cli.store import study as record
from anc_cli.store.study import Condition, Study
from anc_cli.web.session import Partner


def partner_of(condition: Condition) -> Partner:
    """The partner a condition names."""
    if condition.robot is not None:
        return Partner(condition.partner, condition.robot.stem, condition.robot)
    name = condition.partner.split(":", 1)[1]
    return Partner(condition.partner, f"{name} (baseline)", None, name)


@dataclass
class Progress:
    """Where one participant stands: their id, their order, the games they have played."""

    study: Study
    folder: Path
    participant: str
    number: int | None = None
    order: list[str] = field(default_factory=list)
    session: int | None = None
    played: int = 0  # games saved so far

    def register(self) -> None:
        """(At the first game.) The participant's number and order, and a session."""
        if self.number is None:
            self.number, self.order = record.new_participant(self.folder, self.study,
                                                             self.participant)
            self.session = record.new_session(self.folder, self.participant)

    def next_game(self) -> tuple[Condition, int] | None:
        """The condition and game number (1 on) of the next game; None once all are played."""
        per = self.study.games_per_condition
        if self.played >= per * len(self.study.conditions):
            return None
        return self.study.condition(self.order[self.played // per]), self.played % per + 1

    def describe_next(self) -> dict[str, Any]:
        """The page's words for the next game (or the study's end)."""
        coming = self.next_game()
        if coming is None:
            return {"type": "done", "games": self.played}
        condition, game = coming
        return {"type": "next", "condition": condition.name, "instruction":
                condition.instruction, "game": game, "of": self.study.games_per_condition,
                "played": self.played,
                "total": self.study.games_per_condition * len(self.study.conditions)}

    def saved(self, condition: Condition, game: int, file: Path, played: dict) -> None:
        record.add_game(self.folder, self.participant, self.session, condition.name, game,
                        file, played)
        if played["finished"]:
            self.played += 1

    def close(self) -> None:
        if self.session is not None:
            record.end_session(self.folder, self.session)
