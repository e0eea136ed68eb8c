"""A study's learning curves (``anc study status``, ``anc report STUDY``): each participant's
games by number in each condition, games to competence, waits, the mutants spent a game, and
the test between a learning condition and its frozen control."""

from __future__ import annotations

import json

import pytest

from anc_cli.cli import app
from anc_cli.report.learning import games_to_competence, learning_curves
from anc_cli.store.study import (
    add_game,
    new_participant,
    new_session,
    open_record,
    read_study,
    status,
)

STUDY = """
[study]
name = "learning or frozen"
games_per_condition = 6
seconds = 20

[[conditions]]
name = "learning"
partner = "baseline:straight"

[[conditions]]
name = "frozen"
partner = "baseline:wave"
"""
# each participant's six games a condition (W won, . not): the learning ones win from game 2 or 3
LEARNING = ["..WWWW", ".WWWWW", ".W.WWW"]
FROZEN = ["......", ".W....", "..W..."]


@pytest.mark.parametrize(("won", "expected"), [
    ("WWWWW", 0), ("..WWWW.W", 1), ("W.WWW", 0), ("..WW.W.WW", None), ("WWW", None),
    ("....W.WWW", 4)])
def test_games_to_competence_counts_the_games_before_four_of_five_won(won, expected):
    assert games_to_competence([c == "W" for c in won]) == expected


def study_folder(tmp_path):
    source = tmp_path / "study.toml"
    source.write_text(STUDY)
    study, folder = read_study(source), tmp_path / "record"
    open_record(folder, study)
    for k, (learnt, frozen) in enumerate(zip(LEARNING, FROZEN, strict=True)):
        participant = f"p{k:08d}"
        new_participant(folder, study, participant)
        session = new_session(folder, participant)
        lineage = folder / "learning" / f"{participant}-learning"
        lineage.mkdir(parents=True)
        kept = []
        for condition, games in (("learning", learnt), ("frozen", frozen)):
            for n, result in enumerate(games, start=1):
                name = f"game-{participant}-{condition}-{n}.h5"
                add_game(folder, participant, session, condition, n, folder / name,
                         {"outcome": "won" if result == "W" else None, "finished": True,
                          "partner": "baseline:straight", "ticks_played": 1200})
                if condition == "learning":
                    kept.append({"number": n, "path": str(folder / name), "robot": n - 1,
                                 "outcome": None, "top_height_m": 0.9 + 0.1 * n,
                                 "wave_activity": 0.1, "finished": True, "wait_s": 3.0})
        (lineage / "lineage.json").write_text(json.dumps({"format": 1, "participant":
                                                          participant, "robots": [],
                                                          "games": kept}))
    return folder


def test_curves_by_participant_and_condition_with_the_test_between(tmp_path):
    folder = study_folder(tmp_path)
    curves = learning_curves(folder, status(folder))
    learning, frozen = curves["by_condition"]["learning"], curves["by_condition"]["frozen"]
    assert learning["learns"] and not frozen["learns"]
    assert learning["won_by_game"] == pytest.approx([0, 2 / 3, 2 / 3, 1, 1, 1], abs=1e-4)
    assert learning["competent"] == 3 and learning["games_to_competence_median"] == 1
    assert frozen["competent"] == 0 and frozen["games_to_competence_median"] is None
    assert learning["top_height_by_game"] == pytest.approx([1.0, 1.1, 1.2, 1.3, 1.4, 1.5])
    assert learning["wait_s"] == {"p50": 3.0, "p95": 3.0}
    first = next(c for c in curves["by_participant"] if c["condition"] == "learning")
    assert [p["robot"] for p in first["games"]] == [0, 1, 2, 3, 4, 5]
    (test,) = curves["tests"]
    assert test["conditions"] == ["frozen", "learning"] and test["a12"] == 0.0
    assert 0.0 < test["p_value"] < 0.2 and test["n"] == [3, 3]


def test_study_status_and_report_show_the_curves(tmp_path, runner):
    folder = study_folder(tmp_path)
    shown = runner.invoke(app, ["study", "status", str(folder), "--json"])
    assert shown.exit_code == 0, shown.output
    assert json.loads(shown.stdout)["learning"]["by_condition"]["learning"]["competent"] == 3
    assert "learning, by condition" in runner.invoke(app, ["study", "status", str(folder)]).stdout
    made = runner.invoke(app, ["report", str(folder), "--out", str(tmp_path / "report")])
    assert made.exit_code == 0, made.output
    page = (tmp_path / "report" / "report.md").read_text()
    assert "## Learning curves" in page and "Mann-Whitney" in page
    assert (tmp_path / "report" / "study-learning.png").stat().st_size > 10_000
