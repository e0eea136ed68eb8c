"""``anc serve`` as a study server a lab can trust: robots found by their hash wherever the
server starts, every save off the event loop and never half made, per-game counters, one
participant across reloads (a real browser: tests/test_browser.py), games that name their robot
by its sha256, the record's schema version, the frame's geometry from the simulator, the cap on
games at once."""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from starlette.testclient import TestClient

from anc_cli.cli import app
from anc_cli.config import ControllerConfig, WorldConfig
from anc_cli.evolve.climber import ClimbState
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.fitness import evaluate
from anc_cli.sim.game import exit_height
from anc_cli.stages.evolve import initial_of, layout_of, load_problem
from anc_cli.stages.record import Ticker
from anc_cli.store import study as record
from anc_cli.store.evolution import write_evolution
from anc_cli.store.format import InputRef, read_artefact, sha256_file
from anc_cli.store.trace import read_trace
from anc_cli.web import runtime
from anc_cli.web.app import make_app
from anc_cli.web.partners import baseline_partner, robot_partner
from anc_cli.web.recordings import recording
from anc_cli.web.server import prepare
from anc_cli.web.session import PlaySession, save_game
from anc_cli.web.settings import ServeSettings, settings_from_file
from anc_cli.web.studying import Progress
from tests.test_evolve import ROOT, one_error_line

GOLDEN = ROOT / "tests" / "golden"
LOW = ROOT / "traces" / "low.h5"  # a passive human: squeeze, release, then nothing
NETS = ("timing", "wave", "position", "presence")
ORIGIN = {"origin": "http://testserver"}
STUDY = """
[study]
name = "trust"
games_per_condition = 1
seconds = 2

[[conditions]]
name = "first"
instruction = "stay mostly passive"

[[conditions]]
name = "second"
instruction = "do most of the work"
partner = "baseline:wave"
"""


def lifting_robot(folder: Path, name: str = "evolved-low-partners.h5", seed: int = 0) -> Path:
    """A finished run in ``folder`` whose robot lifts the ball out beside a passive human
    (the partner robots' wiring, every W3 row favouring *right*), its nets copied beside it
    and its inputs recorded as ``make all`` records them: relative to the folder the run was
    made in (``artefacts/timing.h5``, ``traces/low.h5``), which is not where it is read."""
    folder.mkdir(parents=True, exist_ok=True)
    wiring = ControllerConfig(initiator_gene=True, touch_gene=True, latch_weight=1.0,
                              ball_weight=0.0)
    problem = load_problem((LOW,), GOLDEN, wiring, seed=0)[0]
    layout = layout_of(problem)
    blocks = layout.unravel(initial_of(problem))
    blocks["w3"] = np.tile([0.0, 0.0, 3.0], (problem.trace.world.n_joints, 1))
    genes = layout.ravel(blocks)
    cfg = EvolveConfig()
    first = evaluate(problem, genes, 0)
    assert first.outcome == "won"
    state = ClimbState.start(genes, first, cfg)
    inputs = [InputRef("trace", "traces/low.h5", sha256_file(LOW))]
    for net in NETS:
        shutil.copy(GOLDEN / f"{net}.h5", folder / f"{net}.h5")
        inputs.append(InputRef("weights", f"artefacts/{net}.h5", sha256_file(GOLDEN / f"{net}.h5")))
    return write_evolution(folder / name, state, genes, evolve=cfg, controller=wiring,
                           world=problem.trace.world, layout=layout, seed=seed, inputs=inputs,
                           elapsed_s=0.0, done=True, summary={})


def passive_keys(tick: int) -> tuple[list[str], bool]:
    """What the passive trace holds at ``tick`` (its keys, and whether it releases then)."""
    trace = read_trace(LOW)
    move, bend = int(trace.move[tick]), int(trace.bend[tick])
    held = (["left"] if move < 0 else ["right"] if move > 0 else []) + \
        (["up"] if bend > 0 else ["down"] if bend < 0 else [])
    return held, tick == trace.release_tick


# ------------------------------------------------------------------ robots found by hash
def test_a_robot_offered_from_another_folder_plays_and_its_game_names_its_hash(tmp_path):
    """``anc serve --robots /abs/folder`` started in an empty folder: the robot loads (its
    nets found beside it by their hash), a passive player beside it wins through the
    websocket, and the saved game records the robot as an input with its sha256."""
    import websockets

    robot = lifting_robot(tmp_path / "elsewhere" / "artefacts")
    empty = tmp_path / "empty"
    empty.mkdir()
    process = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                                "--seconds", "10", "--robots", str(robot.parent.resolve()),
                                "--out-dir", "games"], cwd=empty, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        assert line.startswith("anc serve: playing at "), process.stderr.read()
        url = line.split()[4]

        async def passive_game() -> dict:
            trace = read_trace(LOW)
            async with websockets.connect(url.replace("http", "ws") + "ws",
                                          origin=url.rstrip("/")) as ws:
                hello = json.loads(await ws.recv())
                assert "robot:evolved-low-partners" in [p["id"] for p in hello["partners"]]
                await ws.send(json.dumps({"type": "start",
                                          "partner": "robot:evolved-low-partners"}))
                async for text in ws:
                    message = json.loads(text)
                    if message["type"] == "frame" and message["tick"] < trace.ticks:
                        held, release = passive_keys(message["tick"])
                        await ws.send(json.dumps({"type": "keys", "held": held}))
                        if release:
                            await ws.send(json.dumps({"type": "release"}))
                    elif message["type"] == "over":
                        return message
            raise AssertionError("no game over")

        over = asyncio.run(passive_game())
    finally:
        process.terminate()
        process.wait(timeout=30)
    assert over["outcome"] == "won"
    saved = read_artefact(empty / "games" / over["saved"])
    assert [(ref.kind, ref.sha256) for ref in saved.inputs] == [("evolution", sha256_file(robot))]
    assert saved.meta["played"]["partner_sha256"] == sha256_file(robot)


def test_anc_replay_of_a_run_read_from_another_folder_finds_its_nets(runner, tmp_path,
                                                                   monkeypatch):
    robot = lifting_robot(tmp_path / "copy" / "artefacts")
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["replay", str(robot), "--trace", str(LOW), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["outcome"] == "won"
    result = runner.invoke(app, ["replay", str(robot), "--json"])  # its own trace: not found
    assert result.exit_code == 2
    said = one_error_line(result)
    assert "traces/low.h5" in said and sha256_file(LOW)[:12] in said and "beside" in said


def test_a_robot_that_cannot_be_loaded_stops_the_server_before_it_starts(runner, tmp_path):
    robot = lifting_robot(tmp_path / "robots")
    (robot.parent / "wave.h5").unlink()  # a net of its gone
    result = runner.invoke(app, ["serve", "--robots", str(robot.parent), "--port", "0",
                                 "--out-dir", str(tmp_path / "games")])
    assert result.exit_code == 2
    said = one_error_line(result)
    assert "artefacts/wave.h5" in said and "sha256" in said
    assert not (tmp_path / "games").exists()


# ------------------------------------------------------------------ saves off the loop
def a_played_session(folder: Path, ticks: int = 30) -> PlaySession:
    session = PlaySession(baseline_partner("straight"), 2.0, folder, "p00000001")
    session.hold(["left"])
    for _ in range(ticks):
        session.step()
    return session


def studied(folder: Path) -> Progress:
    study_file = folder / "study.toml"
    study_file.write_text(STUDY)
    study = record.read_study(study_file)
    record.open_record(folder, study)
    progress = Progress(study, folder, "p00000001")
    progress.register()
    return progress


@pytest.mark.parametrize("cut_after", ["0 turns", "1 turn", "2 turns", "3 turns", "1 ms",
                                       "10 ms", "50 ms", "200 ms", "no cut"])
def test_a_cancel_at_any_point_of_the_save_leaves_the_game_and_its_row_or_neither(
        tmp_path, cut_after):
    """The game's file and its study row are written in one thread call that a cancel
    cannot cut: a cancel at every await of the save path (each turn of the event loop, and
    at times while the thread writes) leaves both, or (before the thread started) neither."""
    progress = studied(tmp_path)
    session = a_played_session(tmp_path)
    condition, game = progress.next_game()

    def keep(path: Path) -> None:
        time.sleep(0.02)  # (a busy record: the row comes a little after the file)
        progress.saved(condition, game, path, session.played(False, None))

    async def cut() -> None:
        task = asyncio.ensure_future(save_game(session, False, None, keep))
        amount, unit = cut_after.split()
        if unit.startswith("turn"):
            for _ in range(int(amount)):
                await asyncio.sleep(0)
        elif unit == "ms":
            await asyncio.sleep(int(amount) / 1000)
        else:
            await task
            return
        task.cancel()  # (no effect if the save has ended by now)
        try:
            await task
        except asyncio.CancelledError:
            pass

    asyncio.run(cut())
    files = sorted(tmp_path.glob("game-*.h5"))
    rows = record.status(tmp_path)["games"]
    assert (len(files), rows) in ((0, 0), (1, 1))
    assert len(files) == 1 or cut_after == "0 turns"
    if files:
        read_artefact(files[0])  # whole, not a half-written file


def test_a_game_cut_by_the_page_going_is_saved_off_the_event_loop(tmp_path, monkeypatch):
    """The unfinished game's save and its row run in a worker thread, not on the loop, while
    the loop goes on serving (a tick counted every millisecond meanwhile)."""
    savers = []
    real_save = PlaySession.save

    def slow_save(self, finished, ticker=None):
        savers.append(threading.current_thread())
        time.sleep(0.2)
        return real_save(self, finished, ticker)

    monkeypatch.setattr(PlaySession, "save", slow_save)
    session = a_played_session(tmp_path)

    async def cut_game() -> int:
        loop_thread, turns = threading.current_thread(), 0
        saving = asyncio.ensure_future(save_game(session, False, None, lambda path: None))

        async def beat() -> None:
            nonlocal turns
            while not saving.done():
                turns += 1
                await asyncio.sleep(0.001)

        await asyncio.gather(saving, beat())
        assert savers and savers[0] is not loop_thread
        return turns

    assert asyncio.run(cut_game()) > 50  # the loop turned while the 200-ms save ran
    assert len(list(tmp_path.glob("game-*.h5"))) == 1


def test_a_connection_dropped_mid_game_keeps_the_game_and_its_study_row(tmp_path):
    study_file = tmp_path / "study.toml"
    study_file.write_text(STUDY.replace("seconds = 2", "seconds = 30"))
    settings = prepare(tmp_path / "games", None, None, None, "127.0.0.1", 20.0, "", study_file)
    settings.countdown_s = 0
    with TestClient(make_app(settings)) as client:
        client.get("/")
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            ws.receive_json()
            ws.send_text(json.dumps({"type": "start"}))
            while ws.receive_json().get("tick", 0) < 20:
                pass
        deadline = time.monotonic() + 10
        while record.status(settings.out_dir)["games"] == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
    found = record.status(settings.out_dir)
    assert found["games"] == 1 and len(settings.games_saved) == 1
    assert not found["by_participant"][0]["games"][0]["finished"]


# ------------------------------------------------------------------ per-game state
def test_pings_and_dropped_messages_belong_to_their_game(tmp_path):
    settings = ServeSettings(out_dir=tmp_path, partners=[baseline_partner("straight")],
                             seconds=2.0, countdown_s=0)
    with TestClient(make_app(settings)) as client:
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            ws.receive_json()
            ws.send_text("not json")  # dropped between games: no game's
            pings = []
            for game in range(2):
                ws.send_text(json.dumps({"type": "start", "partner": "baseline:straight"}))
                if game == 1:
                    ws.send_text("not json either")  # this game's one
                while (message := ws.receive_json())["type"] != "over":
                    if message["type"] == "ping":
                        pings.append(message["id"])
                        if game == 1 and len(pings) > 1:  # game 1's pong, late
                            ws.send_text(json.dumps({"type": "pong", "id": pings[0]}))
    first, second = (read_artefact(path).meta["played"] for path in settings.games_saved)
    assert first["dropped_messages"] == 0 and second["dropped_messages"] == 1
    assert second["round_trip_ms"]["count"] == 0  # game 1's ping is not game 2's


def test_unanswered_pings_are_forgotten():
    from anc_cli.web.session import GameLink

    link = GameLink()
    first = link.ping(0.0)
    for k in range(1, 30):
        link.ping(float(k))
    assert len(link.pings) <= 11 and link.pong(first, 30.0) is None


# ------------------------------------------------------------------ participants
def participant_cookie(client: TestClient) -> str:
    client.get("/")
    return client.cookies["anc_participant"]


def test_a_reload_is_the_same_participant_and_a_second_tab_is_refused(tmp_path):
    settings = ServeSettings(out_dir=tmp_path, partners=[baseline_partner("straight")],
                             seconds=2.0, countdown_s=0)
    with TestClient(make_app(settings)) as client:
        cookie = participant_cookie(client)
        client.get("/")  # a reload keeps it
        assert client.cookies["anc_participant"] == cookie
        participant = runtime.participant_of(cookie, settings.secret)
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            assert ws.receive_json()["player"] == participant
            with client.websocket_connect("/ws", headers=ORIGIN) as second:
                refused = second.receive_json()
                assert refused["type"] == "refused" and "another tab" in refused["message"]
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:  # the first one closed
            assert ws.receive_json()["player"] == participant


def test_a_forged_participant_cookie_is_a_new_participant(tmp_path):
    settings = ServeSettings(out_dir=tmp_path, partners=[baseline_partner("straight")])
    with TestClient(make_app(settings)) as client:
        forged = runtime.signed("p00000001", b"not the server's secret")
        given = client.get("/", headers={"cookie": f"anc_participant={forged}"})
        made = given.cookies["anc_participant"]
        assert made != forged and runtime.participant_of(made, settings.secret)
        assert runtime.participant_of(forged, settings.secret) is None


def test_a_study_participant_who_comes_back_resumes_at_their_next_game(tmp_path):
    study_file = tmp_path / "study.toml"
    study_file.write_text(STUDY)
    settings = prepare(tmp_path / "games", None, None, None, "127.0.0.1", 20.0, "", study_file)
    settings.countdown_s = 0
    with TestClient(make_app(settings)) as client:
        client.get("/")
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            player = ws.receive_json()["player"]
            ws.send_text(json.dumps({"type": "start"}))
            while ws.receive_json()["type"] != "over":
                pass
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:  # a reconnect
            assert ws.receive_json()["player"] == player
            coming = ws.receive_json()
            assert coming["type"] == "next" and coming["played"] == 1
            ws.send_text(json.dumps({"type": "start"}))
            while ws.receive_json()["type"] != "over":
                pass
    found = record.status(settings.out_dir)
    assert found["participants"] == 1 and found["sessions"] == 2
    participant = found["by_participant"][0]
    assert participant["id"] == player
    assert [g["condition"] for g in participant["games"]] == participant["order"]


# ------------------------------------------------------------------ games name their robot
def test_replay_refuses_a_game_whose_robot_file_changed(tmp_path):
    robots = tmp_path / "robots"
    robot = lifting_robot(robots)
    settings = prepare(tmp_path / "games", robots, None, None, "127.0.0.1", 2.0, "")
    settings.countdown_s = 0
    with TestClient(make_app(settings)) as client:
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            ws.receive_json()
            ws.send_text(json.dumps({"type": "start", "partner": "robot:evolved-low-partners"}))
            while ws.receive_json()["type"] != "over":
                pass
        key = f"games:{settings.games_saved[0].name}"
        assert client.get(f"/api/recordings/{key}").status_code == 200
        lifting_robot(robots, "other.h5", seed=1)
        os.replace(robots / "other.h5", robot)  # another run at the game's robot's path
        refused = client.get(f"/api/recordings/{key}")
        assert refused.status_code == 422
        assert "sha256" in refused.text and len(refused.text.splitlines()) == 1


def test_a_recording_is_simulated_once_while_its_files_are_unchanged(tmp_path, monkeypatch):
    session = a_played_session(tmp_path, ticks=40)
    path = session.save(True, Ticker(0.0, session.cfg.control_dt))
    played = []
    import anc_cli.web.recordings as recordings

    real = recordings._replayed_game
    monkeypatch.setattr(recordings, "_replayed_game",
                        lambda *args: played.append(1) or real(*args))
    assert recording(path) == recording(path) and len(played) == 1


# ------------------------------------------------------------------ the record's version
def test_the_study_record_has_a_schema_version_and_refuses_a_newer_one(tmp_path, runner):
    progress = studied(tmp_path)
    with sqlite3.connect(tmp_path / record.DATABASE) as db:
        assert db.execute("pragma user_version").fetchone()[0] == record.VERSION
        db.execute("pragma user_version = 0")  # a record made before the version
    assert record.status(tmp_path)["participants"] == 1  # read as it was
    progress.close()
    with sqlite3.connect(tmp_path / record.DATABASE) as db:
        db.execute(f"pragma user_version = {record.VERSION + 1}")
    result = runner.invoke(app, ["study", "status", str(tmp_path)])
    assert result.exit_code == 2
    assert "newer than this anc reads" in one_error_line(result)


# ------------------------------------------------------------------ geometry, settings, cap
def test_the_exit_drawn_is_the_simulators(tmp_path):
    cfg = WorldConfig(ball_radius=0.09)
    session = PlaySession(baseline_partner("straight"), 2.0, tmp_path, "p00000001", world=cfg)
    assert session.world_info()["exit_height"] == exit_height(cfg) == cfg.robot_height + 0.09
    for _ in range(5):
        session.step()
    drawn = recording(session.save(True, Ticker(0.0, cfg.control_dt)))["world"]
    assert drawn["exit_height"] == exit_height(cfg) and drawn["floor"] == 0.0


def test_the_workers_settings_are_a_file_only_the_server_can_read(tmp_path):
    from anc_cli.web.server import write_settings

    robot = lifting_robot(tmp_path / "robots")
    settings = prepare(tmp_path / "games", None, robot_partner(robot), "secret-token",
                       "0.0.0.0", 20.0, "")
    settings.runtime_dir = tmp_path / "run"
    settings.runtime_dir.mkdir(mode=0o700)
    path = write_settings(settings)
    assert path.stat().st_mode & 0o777 == 0o600
    again = settings_from_file(path)
    assert again.token == "secret-token" and again.secret == settings.secret
    assert again.fixed.robot.sha256 == sha256_file(robot)
    assert "secret-token" not in json.dumps(dict(os.environ))
    lifting_robot(tmp_path / "robots", "other.h5", seed=1)
    os.replace(robot.parent / "other.h5", robot)  # changed since the server loaded it
    with pytest.raises(Exception, match="changed since the server started"):
        settings_from_file(path)


def test_a_page_beyond_max_games_is_told_the_server_is_full(tmp_path):
    settings = ServeSettings(out_dir=tmp_path, partners=[baseline_partner("straight")],
                             seconds=2.0, countdown_s=0, max_games=1)
    with TestClient(make_app(settings)) as client:
        with client.websocket_connect("/ws", headers=ORIGIN) as first:
            assert first.receive_json()["type"] == "hello"
            with TestClient(make_app(settings)) as other:  # another page, another participant
                with other.websocket_connect("/ws", headers=ORIGIN) as second:
                    full = second.receive_json()
            assert full["type"] == "full" and "try again in a minute" in full["message"]
        with client.websocket_connect("/ws", headers=ORIGIN) as again:  # its slot is free
            assert again.receive_json()["type"] == "hello"


def test_the_ticker_moves_on_after_a_stall_instead_of_a_burst():
    ticker = Ticker(start=0.0, dt=0.02)
    ticker.tick(0.0)
    ticker.tick(1.0)  # a 1-s stall: tick 1 was due at 0.02
    assert ticker.stalls == 1 and ticker.wait(1.0) == pytest.approx(0.02)
    ticker.rebase(5.0)  # (a pause)
    assert ticker.wait(5.0) == 0.0 and ticker.wait(4.99) == pytest.approx(0.01)


def test_a_reloaded_page_waits_for_its_old_page_to_let_go(tmp_path, monkeypatch):
    """A reload connects while the old page's connection may still be closing: the new page
    waits for the participant's lock (runtime.RELOAD_GRACE_S) and has it once the old page lets
    go; beside a page that plays on, the wait ends with none (the second tab is refused)."""
    monkeypatch.setattr(runtime, "RELOAD_GRACE_S", 1.0)
    participant = runtime.new_participant()

    async def reload(let_go_after_s: float | None) -> tuple[bool, float]:
        old = runtime.take_participant(tmp_path, participant)
        loop = asyncio.get_running_loop()
        if let_go_after_s is not None:
            loop.call_later(let_go_after_s, old.release)
        start = loop.time()
        held = await runtime.wait_for_participant(tmp_path, participant)
        waited = loop.time() - start
        for lock in (held, old):
            if lock is not None:
                lock.release()
        return held is not None, waited

    taken, waited = asyncio.run(reload(0.3))
    assert taken and 0.3 <= waited < 1.0
    taken, waited = asyncio.run(reload(None))
    assert not taken and waited >= 1.0
