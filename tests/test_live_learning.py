"""Live learning (``anc serve --learn``): a participant's lineage of robots renewed by jobs on
a real Dask cluster (a scheduler and worker processes on 127.0.0.1) while they play; every
robot met is an evolution artefact that ``anc evolve`` reproduces bit for bit from its
inputs; a restarted server goes on from the last robot; a failed job is one line."""

from __future__ import annotations

import json
import logging
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from starlette.testclient import TestClient

from anc_cli.cli import app
from anc_cli.evolve.jobs import JobCluster
from anc_cli.learn.learner import Learner
from anc_cli.learn.lineage import Game, Lineage
from anc_cli.stages.learning import LearnJob, run_job
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import read_artefact, sha256_file
from anc_cli.store.study import read_study
from anc_cli.web.app import make_app
from anc_cli.web.partners import robot_partner
from anc_cli.web.settings import ServeSettings
from tests.test_evolve import one_error_line
from tests.test_serve_trust import ORIGIN, lifting_robot, passive_keys

BUDGET = 4  # mutants a job (a (1+4) generation: the machinery, not the learning)
KILLED_BUDGET = 8  # the killed job's mutants: killed after its first checkpoint


@pytest.fixture(scope="module")
def cluster():
    with JobCluster(workers=1) as jobs:
        yield jobs


@pytest.fixture
def start(tmp_path) -> Path:
    return lifting_robot(tmp_path / "artefacts")


def play(client: TestClient, partner: str, seconds_ticks: int, ws=None) -> tuple[dict,
                                                                                list[dict]]:
    """One passive game through the websocket (``ws``: on a page's open one, else on a new
    one): the world message, then what followed the frames (over, learning)."""
    if ws is None:
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            ws.receive_json()  # hello
            return play(client, partner, seconds_ticks, ws)
    ws.send_json({"type": "start", "partner": partner})
    world, after = None, []
    while True:
        message = ws.receive_json()
        if message["type"] == "world":
            world = message
        elif message["type"] == "frame" and message["tick"] < seconds_ticks:
            held, release = passive_keys(message["tick"])
            ws.send_json({"type": "keys", "held": held})
            if release:
                ws.send_json({"type": "release"})
        elif message["type"] == "over":
            after.append(message)
        elif message["type"] == "learning":
            after.append(message)
            return world, after


def learning_server(tmp_path: Path, start: Path, cluster: JobCluster) -> tuple[TestClient,
                                                                               Learner]:
    learner = Learner(cluster, tmp_path / "games", seed=7, evaluations=BUDGET)
    settings = ServeSettings(out_dir=tmp_path / "games", partners=[], seconds=3.0,
                             fixed=robot_partner(start), countdown_s=0, learner=learner)
    (tmp_path / "games").mkdir(exist_ok=True)
    return TestClient(make_app(settings)), learner


def test_a_players_next_game_is_beside_the_robot_learnt_from_their_games(tmp_path, start,
                                                                         cluster):
    client, learner = learning_server(tmp_path, start, cluster)
    with client:
        client.get("/")  # the participant's cookie
        participant = client.cookies["anc_participant"].split(".")[0]
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            ws.receive_json()  # hello
            world, after = play(client, "robot:evolved-low-partners", 180, ws)
            assert world["robot"] == "robot 0, the one you started beside"
            assert after[-1]["games"][0]["game"] == 1 and after[-1]["games"][0]["robot"] == 0
            learner.wait(participant, timeout_s=120)
            world, after = play(client, "robot:evolved-low-partners", 180, ws)
            assert world["robot"] == "robot 1, learnt from your game 1"
            learner.wait(participant, timeout_s=120)
            world, after = play(client, "robot:evolved-low-partners", 180, ws)
            assert world["robot"] == "robot 2, learnt from your games 1-2"
            learner.wait(participant, timeout_s=120)
    lineage = learner.lineage(participant)
    assert [g.robot for g in lineage.games] == [0, 1, 2]
    assert [p["robot"] for p in after[-1]["games"]] == [0, 1, 2]
    assert all(g.wait_s is not None for g in lineage.games[1:])
    # each game names the robot it was played beside, by path and sha256
    for game, robot in zip(lineage.games, lineage.robots, strict=True):
        inputs = read_artefact(game.path).inputs
        assert [ref.sha256 for ref in inputs] == [robot.sha256]
    # robot 2 learnt from games 1-2, starting at job 1's robot
    second = read_evolution(lineage.robot_path(lineage.robots[2]))
    traces = [ref.sha256 for ref in second.inputs if ref.kind == "trace"]
    assert traces == [sha256_file(g.path) for g in lineage.games[:2]]
    parent = [ref.sha256 for ref in second.inputs if ref.kind == "evolution"]
    assert parent == [sha256_file(lineage.job_path(1))]


def test_anc_evolve_given_a_robots_inputs_makes_it_again_bit_for_bit(tmp_path, start,
                                                                     cluster, runner):
    client, learner = learning_server(tmp_path, start, cluster)
    with client:
        client.get("/")
        participant = client.cookies["anc_participant"].split(".")[0]
        play(client, "robot:evolved-low-partners", 180)
        learner.wait(participant, timeout_s=120)
    job = learner.lineage(participant).job_path(1)
    made = read_evolution(job)
    traces = [ref.path for ref in made.inputs if ref.kind == "trace"]
    again = tmp_path / "again.h5"
    args = ["evolve", *sum((["--trace", t] for t in traces), []), "--start", str(start),
            "--weights-dir", str(start.parent), "--seed", str(made.seed), "--preset", "live",
            "--evaluations", str(BUDGET), "--workers", "1", "--out", str(again), "--quiet"]
    assert runner.invoke(app, args).exit_code == 0
    remade = read_evolution(again)
    assert np.array_equal(remade.state.best().genes, made.state.best().genes)
    assert remade.state.history_score == made.state.history_score
    assert remade.state.evaluations == made.state.evaluations == BUDGET


def test_a_restarted_server_goes_on_from_the_last_robot(tmp_path, start, cluster):
    client, learner = learning_server(tmp_path, start, cluster)
    with client:
        client.get("/")
        cookie = client.cookies["anc_participant"]
        participant = cookie.split(".")[0]
        play(client, "robot:evolved-low-partners", 180)
        learner.wait(participant, timeout_s=120)
    again = Learner(cluster, tmp_path / "games", seed=7, evaluations=BUDGET)
    path, robot = again.robot_for(participant, start, sha256_file(start))
    assert robot.version == 1 and sha256_file(path) == robot.sha256
    assert [g.number for g in again.lineage(participant).games] == [1]


def test_a_job_run_again_after_its_worker_died_gives_the_same_robot(tmp_path, start, cluster,
                                                                    short_trace):
    """A worker killed mid-job: Dask runs the job again (it resumes its checkpoint), and
    the robot is the one an unbroken job makes."""
    def job(out: str) -> LearnJob:
        return LearnJob(games=(short_trace,), parent=start, weights_dir=start.parent,
                        out=tmp_path / out, seed=11, generation=1, evaluations=KILLED_BUDGET)

    killed = job("killed.h5")
    future = cluster.submit(run_job, killed, key="killed-job")
    deadline = time.monotonic() + 120
    while not killed.out.exists() and time.monotonic() < deadline:  # (its first checkpoint)
        time.sleep(0.02)
    assert killed.out.exists() and not future.done()
    assert read_evolution(killed.out).state.evaluations < KILLED_BUDGET  # (killed under way)
    pids = cluster.client.run(os.getpid)
    for pid in pids.values():
        os.kill(pid, signal.SIGKILL)
    summary = future.result(timeout=240)
    assert summary["evaluations"] == KILLED_BUDGET
    run_job(job("unbroken.h5"))
    assert read_evolution(tmp_path / "killed.h5").state.history_score == \
        read_evolution(tmp_path / "unbroken.h5").state.history_score


def test_a_failed_job_is_one_line_and_the_player_plays_on(tmp_path, start, cluster, caplog):
    learner = Learner(cluster, tmp_path / "games", seed=7, evaluations=BUDGET)
    (tmp_path / "games").mkdir()
    learner.robot_for("p00000001", start, sha256_file(start))
    missing = tmp_path / "games" / "gone.h5"
    with caplog.at_level(logging.ERROR, logger="anc.serve"):
        learner.game_played("p00000001", Game(1, str(missing), 0, None, 0.1, 0.0))
        learner.wait("p00000001", timeout_s=120)
    lines = [r.getMessage() for r in caplog.records if "learning job" in r.getMessage()]
    assert len(lines) == 1 and "gone.h5" in lines[0] and "\n" not in lines[0]
    path, robot = learner.robot_for("p00000001", start, sha256_file(start))
    assert robot.version == 0 and path == start


def test_anc_evolve_start_is_an_input_and_needs_the_same_controller(tmp_path, start, runner,
                                                                    short_trace):
    out = tmp_path / "warm.h5"
    base = ["evolve", "--trace", str(short_trace), "--weights-dir", str(start.parent),
            "--start", str(start), "--evaluations", "2", "--workers", "1", "--quiet"]
    assert runner.invoke(app, [*base, "--preset", "live", "--out", str(out)]).exit_code == 0
    made = read_evolution(out)
    assert np.array_equal(made.initial, read_evolution(start).state.best().genes)
    assert [ref.sha256 for ref in made.inputs if ref.kind == "evolution"] == \
        [sha256_file(start)]
    line = one_error_line(runner.invoke(app, [*base, "--out", str(tmp_path / "cold.h5")]))
    assert "was evolved with" in line and "a start needs the same controller options" in line


def test_a_study_condition_may_learn_or_be_frozen(tmp_path, start):
    study = tmp_path / "study.toml"
    study.write_text(f"""
[study]
name = "learning"
[[conditions]]
name = "learning"
robot = "{start}"
learn = true
probe_every = 3
[[conditions]]
name = "frozen"
robot = "{start}"
learn = false
""")
    learning, frozen = read_study(study).conditions
    assert (learning.learn, learning.probe_every, frozen.learn) == (True, 3, False)
    study.write_text('[study]\nname = "x"\n[[conditions]]\nname = "a"\nlearn = true\n')
    with pytest.raises(Exception, match="learn = true needs a robot"):
        read_study(study)


def test_a_lineage_index_of_another_format_is_one_line(tmp_path):
    folder = tmp_path / "p1"
    folder.mkdir()
    (folder / "lineage.json").write_text(json.dumps({"format": 99}))
    with pytest.raises(ValueError, match="lineage format 99"):
        Lineage.load(folder)
