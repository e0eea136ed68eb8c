"""Studies (``anc serve --study``): the study file checked before the server starts, each
participant registered with a server id and a counterbalanced order of conditions, every game
in the SQLite record, two players at once, ``anc study status`` and ``anc study export``
(a folder per condition, split by participant) feeding ``anc evolve`` and ``anc replay``."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest
from starlette.testclient import TestClient

from anc_cli.cli import app
from anc_cli.store.study import read_study
from anc_cli.store.trace import read_trace
from anc_cli.web.app import make_app
from anc_cli.web.server import prepare
from tests.test_evolve import GOLDEN, ROOT, one_error_line
from tests.test_web import ORIGIN

STUDY = """
[study]
name = "two conditions"
intro = "Two parts of two games. Nothing personal is asked."
games_per_condition = 2
seconds = 2
held_out_every = 2

[[conditions]]
name = "busy"
instruction = "Do most of the work."
partner = "baseline:straight"

[[conditions]]
name = "passive"
instruction = "Stay mostly passive."
partner = "baseline:wave"
"""


@pytest.fixture
def study_file(tmp_path) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    return path


def participant_plays(client: TestClient, seen: list) -> None:
    """One participant: every game of the study, to the study's end."""
    with client.websocket_connect("/ws", headers=ORIGIN) as ws:
        hello = ws.receive_json()
        assert hello["study"]["conditions"] == 2 and hello["partners"] == []
        messages = [hello]
        while True:
            ws.send_text(json.dumps({"type": "start"}))
            while (message := ws.receive_json())["type"] not in ("next", "done"):
                if message["type"] == "world":
                    messages.append(message)
            messages.append(message)
            if message["type"] == "done":
                break
        seen.append(messages)


def test_participants_play_every_condition_in_a_counterbalanced_order(runner, study_file,
                                                                       tmp_path):
    folder = tmp_path / "record"
    settings = prepare(folder, None, None, None, "127.0.0.1", 20.0, "", study_file)
    settings.countdown_s = 0
    assert settings.seconds == 2  # the study's
    seen: list = []
    with TestClient(make_app(settings)) as client:
        players = [threading.Thread(target=participant_plays, args=(client, seen))
                   for _ in range(2)]  # two players at once
        for player in players:
            player.start()
        for player in players:
            player.join(timeout=120)
    status = json.loads(runner.invoke(app, ["study", "status", str(folder), "--json"]).stdout)
    assert status["participants"] == 2 and status["games"] == 8 and status["sessions"] == 2
    orders = sorted(tuple(p["order"]) for p in status["by_participant"])
    assert orders == [("busy", "passive"), ("passive", "busy")]  # counterbalanced
    for participant in status["by_participant"]:
        conditions = [g["condition"] for g in participant["games"]]
        assert conditions == [c for c in participant["order"] for _ in range(2)]
    assert status["conditions"]["busy"]["games"] == 4 == status["conditions"]["passive"]["games"]
    for messages in seen:  # each game beside its condition's partner
        partners = [m["partner"]["id"] for m in messages if m["type"] == "world"]
        assert sorted(set(partners)) == ["baseline:straight", "baseline:wave"]
    report = runner.invoke(app, ["report", str(folder), "--out", str(tmp_path / "report"),
                                 "--json"])
    made = json.loads(report.stdout)
    assert made["study"]["games"] == 8 and (tmp_path / "report" / "study-outcomes.png").exists()
    page = (tmp_path / "report" / "index.html").read_text()
    assert "By condition" in page and "By participant" in page and "passive" in page
    exported = tmp_path / "sets"
    done = json.loads(runner.invoke(app, ["study", "export", str(folder), "--out",
                                          str(exported), "--json"]).stdout)
    assert done["conditions"] == {"busy": {"train": 2, "held-out": 2},
                                  "passive": {"train": 2, "held-out": 2}}
    held = {p.stem.split("-")[0] for p in (exported / "busy" / "held-out").glob("*.h5")}
    numbered = {p["id"]: p["number"] for p in status["by_participant"]}
    assert {numbered[pid] for pid in held} == {1}  # every 2nd participant, all their games
    assert read_trace(next((exported / "passive" / "train").glob("*.h5"))).producer == "human"
    evolved = tmp_path / "robot.h5"
    run = runner.invoke(app, ["evolve", "--trace", str(exported / "passive" / "train"),
                              "--weights-dir", str(GOLDEN), "--evaluations", "2", "--out",
                              str(evolved), "--quiet"])
    assert run.exit_code == 0, run.output
    replay = runner.invoke(app, ["replay", str(evolved), "--trace",
                                 str(exported / "passive" / "held-out"), "--json"])
    assert replay.exit_code == 0 and json.loads(replay.stdout)["traces"] == 2


@pytest.mark.parametrize(("text", "said"), [
    ("colour = 'red'\n" + STUDY, "the file: unknown key 'colour'"),
    (STUDY.replace("seconds = 2", "second = 2"), "[study]: unknown key 'second'"),
    (STUDY.replace('partner = "baseline:wave"', 'robot = "no-such-robot.h5"'),
     "condition 'passive': robot no-such-robot.h5 is missing"),
    (STUDY.replace('partner = "baseline:wave"', 'partner = "baseline:dancer"'),
     "condition 'passive': partner must be one of"),
    (STUDY.replace('name = "passive"', 'name = "busy"'), "names a condition twice"),
    (STUDY.replace("games_per_condition = 2", "games_per_condition = 0"),
     "games_per_condition must be a number of at least 1"),
    ("[study\nname = 1", "is not a TOML study file"),
    (STUDY.replace('name = "busy"', 'name = "busy"\nquestions = "How helpful?"'),
     "condition 'busy': questions must be a list of at most 8 texts"),
])
def test_a_bad_study_file_is_one_line_before_the_server_starts(runner, tmp_path, text, said):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    line = one_error_line(runner.invoke(app, ["serve", "--port", "0", "--study", str(path),
                                              "--out-dir", str(tmp_path / "r")]))
    assert line.startswith(f"anc: error: {path}: ") and said in line
    assert not (tmp_path / "r" / "study.sqlite").exists()


def test_a_study_takes_a_robot_and_a_record_holds_one_study(runner, study_file, tmp_path):
    robot = tmp_path / "robot.h5"
    assert runner.invoke(app, ["evolve", "--trace", str(ROOT / "traces" / "low.h5"),
                               "--weights-dir", str(GOLDEN), "--evaluations", "1", "--out",
                               str(robot), "--quiet"]).exit_code == 0
    study_file.write_text(STUDY.replace('partner = "baseline:wave"', 'robot = "robot.h5"'))
    study = read_study(study_file)
    assert study.condition("passive").partner == "robot:robot"
    folder = tmp_path / "record"
    prepare(folder, None, None, None, "127.0.0.1", 20.0, "", study_file)
    other = tmp_path / "other.toml"
    other.write_text(STUDY.replace("two conditions", "another study"))
    line = one_error_line(runner.invoke(app, ["serve", "--port", "0", "--study", str(other),
                                              "--out-dir", str(folder)]))
    assert "records another study file" in line
    assert "holds no study record" in one_error_line(
        runner.invoke(app, ["study", "status", str(tmp_path)]))


def test_a_condition_ends_with_its_questions_rated_before_the_next_game(runner, tmp_path):
    """A condition's questions come after its last game: the page is asked them, a start
    before they are answered is asked them again, ratings off the scale or of the wrong
    count are refused, and the record keeps the answers (anc study status, anc report)."""
    source = tmp_path / "study.toml"
    source.write_text(STUDY.replace('name = "busy"', 'name = "busy"\nquestions = '
                                    '["How helpful was the robot?", "How much did it learn?"]'))
    folder = tmp_path / "record"
    settings = prepare(folder, None, None, None, "127.0.0.1", 20.0, "", source)
    settings.countdown_s = 0
    with TestClient(make_app(settings)) as client, \
            client.websocket_connect("/ws", headers=ORIGIN) as ws:
        ws.receive_json()  # hello
        asked = []
        for _ in range(4):  # the four games; busy is first (participant 0's order)
            ws.send_text(json.dumps({"type": "start"}))
            while (message := ws.receive_json())["type"] not in ("next", "done", "questions"):
                pass
            if message["type"] == "questions":
                asked.append(message)
                ws.send_text(json.dumps({"type": "start"}))  # not yet: asked again
                assert ws.receive_json()["type"] == "questions"
                for bad in ([4], [0, 9], [4, 5, 6]):
                    ws.send_text(json.dumps({"type": "answers", "ratings": bad}))
                ws.send_text(json.dumps({"type": "answers", "ratings": [6, 3]}))
                while (after := ws.receive_json())["type"] == "error":
                    pass
                assert after["type"] == "next" and after["instruction"] == "Stay mostly passive."
    assert len(asked) == 1 and asked[0]["condition"] == "busy" and asked[0]["scale"] == [1, 7]
    assert asked[0]["items"] == ["How helpful was the robot?", "How much did it learn?"]
    status = json.loads(runner.invoke(app, ["study", "status", str(folder), "--json"]).stdout)
    assert status["games"] == 4
    assert [(a["question"], a["n"], a["mean"]) for a in status["answers"]["busy"]] == \
        [("How helpful was the robot?", 1, 6), ("How much did it learn?", 1, 3)]
    assert status["by_participant"][0]["answers"] == {"busy": [6, 3]}
    runner.invoke(app, ["report", str(folder), "--out", str(tmp_path / "report")])
    assert "## Questions" in (tmp_path / "report" / "report.md").read_text()
