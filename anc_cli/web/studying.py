"""A participant's way through a study (:mod:`anc_cli.store.study`): registered at their
first game (an id and a number from the server, the conditions in their counterbalanced
order), then each condition's games in turn, each recorded once saved. A participant who
comes back (a reload, a reconnect: the same id, :mod:`anc_cli.web.runtime`) resumes at their
next game, in a new session."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anc_cli.store import study as record
from anc_cli.store.study import Condition, Study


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
    answered: set[str] = field(default_factory=set)  # conditions whose questions are rated

    def resume(self) -> bool:
        """A participant the record knows: their number, order and games played so far
        (True), else nothing (False: they register at their first game)."""
        found = record.participant_record(self.folder, self.participant)
        if found is None:
            return False
        self.number, self.order, self.played = found
        self.answered = {c for c in self.order if record.answered(self.folder,
                                                                  self.participant, c)}
        return True

    def register(self) -> None:
        """(At the first game of this connection.) The participant's number and order (new,
        or the record's), and a session."""
        if self.number is None and not self.resume():
            self.number, self.order = record.new_participant(self.folder, self.study,
                                                             self.participant)
        if self.session is None:
            self.session = record.new_session(self.folder, self.participant)

    def next_game(self) -> tuple[Condition, int] | None:
        """The condition and game number (1 on) of the next game; None once all are played."""
        per = self.study.games_per_condition
        if self.played >= per * len(self.study.conditions):
            return None
        return self.study.condition(self.order[self.played // per]), self.played % per + 1

    def pending(self) -> Condition | None:
        """The condition just played through whose questions are not yet rated (they come
        before the next game)."""
        per = self.study.games_per_condition
        if self.played == 0 or self.played % per:
            return None
        condition = self.study.condition(self.order[self.played // per - 1])
        return condition if condition.questions and condition.name not in self.answered \
            else None

    def answer(self, ratings: list[int]) -> None:
        """Rate the pending condition's questions (ValueError: none pending, or ratings that
        do not fit them)."""
        condition = self.pending()
        if condition is None:
            raise ValueError("no questions are waiting")
        record.add_answers(self.folder, self.participant, condition, ratings)
        self.answered.add(condition.name)

    def describe_next(self) -> dict[str, Any]:
        """The page's words for what comes next: the questions of the condition just played
        through, the next game, or the study's end."""
        asking = self.pending()
        if asking is not None:
            low, high = record.SCALE
            return {"type": "questions", "condition": asking.name,
                    "items": list(asking.questions), "scale": [low, high]}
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


def study_done(study: Study | None, folder: Path, participant: str) -> bool:
    """A study's participant who has played every game and answered every question (their
    next visit is someone new)."""
    if study is None:
        return False
    progress = Progress(study, folder, participant)
    return progress.resume() and progress.next_game() is None and progress.pending() is None
