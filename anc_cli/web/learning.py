"""``anc serve --learn`` on the web side: a participant's next partner is their lineage's
current robot (:class:`anc_cli.learn.learner.Learner`), and each finished game goes to it.

No web library: :class:`anc_cli.web.app.Connection` calls these in a thread (each reads or
writes files).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from anc_cli.learn.learner import Learner
from anc_cli.learn.lineage import Game, Robot
from anc_cli.stages.replay import live_robot
from anc_cli.web.partners import Partner
from anc_cli.web.session import PlaySession


def learning_partner(learner: Learner, participant: str, partner: Partner,
                     wait_s: float = 0.0) -> tuple[Partner, Robot | None]:
    """The partner ``participant`` plays beside in learn mode: their lineage's robot, where
    ``partner`` (the page's choice, or a condition's) is an evolved robot and the start of
    their lineage; a reference robot is played as it is (it has no chromosome to learn
    from). A running job is given up to ``wait_s`` s for its first checkpoint."""
    if partner.robot is None:
        return partner, None
    path, robot = learner.robot_for(participant, partner.robot.path, partner.robot.sha256,
                                    wait_s)
    loaded = partner.robot if robot.version == 0 else live_robot(path)
    return Partner(partner.id, partner.name, loaded), robot


def hand_game(learner: Learner, participant: str, session: PlaySession, path: Path,
              robot: Robot, finished: bool) -> None:
    """Give ``learner`` the game saved at ``path`` (played beside ``robot``)."""
    lineage = learner.lineage(participant)
    result, figures = session.game.episode.result(), session.figures()
    number = 1 + (0 if lineage is None else len(lineage.games))
    learner.game_played(participant, Game(
        number=number, path=str(path), robot=robot.version, outcome=result.outcome,
        top_height_m=figures["top_height_m"], wave_activity=figures["wave_activity"],
        finished=finished, wait_s=session.record.wait_s))


def learning_news(learner: Learner, participant: str, robot: Robot | None) -> dict[str, Any]:
    """What the page shows of learning: the robot played and the games so far (a curve)."""
    lineage = learner.lineage(participant)
    return {"type": "learning", "robot": None if robot is None else robot.label(),
            "version": None if robot is None else robot.version,
            "learning": learner.running(participant),
            "games": [] if lineage is None else lineage.curve()}
