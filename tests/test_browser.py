"""``anc serve`` in a real browser: Debian's chromium, headless, driven by Selenium through
Debian's chromedriver (``scripts/browser_player.py``, real key presses). The player wins and
loses games, and every saved game is a human trace that replays beside its partner to the
outcome the page showed. Skipped, saying so, where the browser or its driver is missing
(``.ci/run`` installs both)."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from anc_cli.cli import app
from anc_cli.store.format import read_artefact
from tests.test_evolve import ROOT

PLAYER = ROOT / "scripts" / "browser_player.py"
pytestmark = pytest.mark.skipif(
    not (shutil.which("chromium") and shutil.which("chromedriver")),
    reason="no chromium and chromedriver here (apt-get install chromium chromium-driver; "
           ".ci/run does)")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``anc serve`` in its own process, 14-s games; (its URL, its games' folder)."""
    games = tmp_path_factory.mktemp("games")
    process = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                                "--seconds", "14", "--out-dir", str(games)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    assert line.startswith("anc serve: playing at "), process.stderr.read()
    yield line.split()[4], games
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=30)


def browser_games(url: str, *options: str) -> list[dict]:
    done = subprocess.run([sys.executable, str(PLAYER), url, *options], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines()]  # (games, then answers)


def replayed_outcome(runner, game: Path, partner: str) -> str | None:
    baseline = partner.split(":")[1]
    result = runner.invoke(app, ["replay", "--baseline", baseline, "--trace", str(game),
                                 "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)["outcome"]


def test_a_scripted_player_wins_and_loses_in_the_browser_and_its_games_replay(runner, server):
    url, folder = server
    games = [*browser_games(url, "--games", "2", "--habits", "high", "--seed", "3",
                            "--partner", "baseline:wave"),
             *browser_games(url, "--games", "1", "--habits", "careless", "--seed", "4")]
    assert len(games) == 3
    shown = [game["outcome"] for game in games]
    assert "won" in shown[:2] and shown[2] == "lost", games  # lifted out; dropped
    for game in games:
        saved = folder / game["saved"]
        artefact = read_artefact(saved, "trace")
        played = artefact.meta["played"]
        assert artefact.summary["producer"] == "human" and played["finished"]
        recorded = played["outcome"] or "undecided"
        assert recorded == game["outcome"]  # what the page showed is what was saved
        assert (replayed_outcome(runner, saved, played["partner"]) or "undecided") == recorded
        assert played["round_trip_ms"]["count"] >= 5 and played["late_ticks"] is not None


STUDY = """
[study]
name = "reloads"
games_per_condition = 1
seconds = 4

[[conditions]]
name = "passive"
instruction = "Stay mostly passive: let the robot do the work."
partner = "baseline:wave"

[[conditions]]
name = "busy"
instruction = "Do most of the work: lift the ball out yourself."
"""


def test_a_reload_resumes_the_study_participant_at_their_next_game(tmp_path):
    """A participant who reloads the page in the middle of a study is the same participant
    (the signed cookie), resumed at their next game: each condition once, in their order.
    Once their study is complete, the next visit is a new participant (a lab's next
    person at the same browser)."""
    from anc_cli.store.study import status

    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    games = tmp_path / "games"
    process = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                                "--study", str(study), "--out-dir", str(games)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        assert line.startswith("anc serve: playing at "), process.stderr.read()
        played = browser_games(line.split()[4], "--games", "3", "--habits", "instructed",
                               "--reload-every", "1", "--seed", "5")
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=30)
    assert len(played) == 3
    assert played[0]["participant"] == played[1]["participant"] != played[2]["participant"]
    record = status(games)
    assert record["participants"] == 2 and record["sessions"] == 3
    participant = record["by_participant"][0]
    assert participant["id"] == played[0]["participant"]
    assert [g["condition"] for g in participant["games"]] == participant["order"]
    assert all(g["finished"] for g in participant["games"])


LEARNING_STUDY = """
[study]
name = "learning"
games_per_condition = 3
seconds = 4

[[conditions]]
name = "passive"
instruction = "Stay mostly passive: let the robot do the work."
robot = "{robot}"
learn = true
questions = ["How helpful was the robot?", "How much did the robot learn from you?"]
"""


def test_a_learning_study_in_the_browser_renews_the_robot_between_games(tmp_path):
    """A study whose condition learns, played in chromium: the page names the robot of
    each game (the start one first, then robots learnt from the player's games), shows
    the games so far, and the record keeps each game beside the robot it was played
    with (a small budget: the machinery, not the learning)."""
    from anc_cli.learn.lineage import Lineage
    from anc_cli.store.study import status
    from tests.test_serve_trust import lifting_robot

    robot = lifting_robot(tmp_path / "artefacts")
    study = tmp_path / "study.toml"
    study.write_text(LEARNING_STUDY.format(robot=robot))
    games = tmp_path / "games"
    log = tmp_path / "serve.log"  # (a file: a pipe no one reads could fill and stall it)
    with log.open("w") as stderr:
        process = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                                    "--study", str(study), "--out-dir", str(games),
                                    "--learn-workers", "1", "--learn-evaluations", "4"],
                                   stdout=subprocess.PIPE, stderr=stderr, text=True)
    try:
        line = process.stdout.readline()
        assert line.startswith("anc serve: playing at "), log.read_text()
        played = browser_games(line.split()[4], "--games", "3", "--habits", "instructed",
                               "--seed", "6", "--screenshot", str(tmp_path / "page.png"))
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=60)
    played, (answers,) = played[:3], played[3:]  # (three games, then the ratings)
    labels = [game["robot"] for game in played]
    assert labels[0] == "You play beside robot 0, the one you started beside.", labels
    assert "learnt from your game" in labels[2], labels
    participant = played[0]["participant"]
    lineage = Lineage.load(games / "learning" / f"{participant}-passive")
    assert [game.number for game in lineage.games] == [1, 2, 3]
    assert lineage.games[2].robot >= 1 and all(g.finished for g in lineage.games)
    assert (tmp_path / "page.png").stat().st_size > 10_000
    record = status(games)  # the questions, asked after the last game
    asked = record["answers"]["passive"]
    assert [item["question"] for item in asked] == ["How helpful was the robot?",
                                                    "How much did the robot learn from you?"]
    assert [item["mean"] for item in asked] == answers["answers"]
    assert record["by_participant"][0]["answers"] == {"passive": answers["answers"]}
