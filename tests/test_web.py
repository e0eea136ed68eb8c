"""``anc serve`` without a browser: the websocket protocol and its checks, the clock, a game
played through the app (Starlette's TestClient) and saved as a trace that replays to the
outcome it records, the token and Origin checks, no file read outside the server's own, and
every bad input one line before the server starts. (``tests/test_browser.py`` plays in a real
browser.)"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from anc_cli.cli import app
from anc_cli.stages.record import Ticker
from anc_cli.store.format import read_artefact
from anc_cli.store.trace import read_trace
from anc_cli.web.app import make_app
from anc_cli.web.partners import baseline_partner, partners_in
from anc_cli.web.protocol import MAX_BYTES, BadMessage, RateLimit, parse
from anc_cli.web.server import prepare
from anc_cli.web.session import PlaySession
from anc_cli.web.settings import ServeSettings
from tests.test_evolve import ROOT, one_error_line

STRAIGHT = baseline_partner("straight")
BUSY = ROOT / "traces" / "high" / "train" / "bot-201.h5"  # a busy bot: it wins beside straight


# ------------------------------------------------------------------ the protocol
@pytest.mark.parametrize("text", [
    '{"type": "start", "partner": "baseline:straight"}', '{"type": "start"}',
    '{"type": "keys", "held": ["left", "up"]}', '{"type": "keys", "held": []}',
    '{"type": "release"}', '{"type": "pong", "id": 7}'])
def test_the_protocols_messages_are_read(text):
    assert parse(text) == json.loads(text)


@pytest.mark.parametrize("text", [
    "not json", "[1, 2]", '{"type": "shout"}', '{"type": "release", "file": "/etc/passwd"}',
    '{"type": "keys"}', '{"type": "keys", "held": ["jump"]}', '{"type": "keys", "held": "up"}',
    '{"type": "keys", "held": ["up", "up", "up", "up", "up"]}', '{"type": "pong", "id": true}',
    '{"type": "pong", "id": -1}', '{"type": "start", "partner": 3}',
    '{"type": "start", "partner": ""}', '{"type": "keys", "held": ["' + "x" * MAX_BYTES + '"]}',
    "[" * 5000])
def test_a_bad_message_is_refused(text):
    with pytest.raises(BadMessage):
        parse(text)
    with pytest.raises(BadMessage):
        parse(text.encode())


def test_the_rate_limit_lets_a_burst_through_then_its_rate():
    limit = RateLimit(per_second=10.0, burst=5.0, tokens=5.0)
    assert [limit.allow(0.0) for _ in range(6)] == [True] * 5 + [False]
    assert limit.allow(0.1) and not limit.allow(0.1)  # one more each tenth of a second


def test_the_ticker_keeps_to_its_deadlines_and_counts_the_late_ticks():
    ticker = Ticker(start=10.0, dt=0.02)
    assert ticker.wait(10.0) == 0.0
    ticker.tick(10.0)
    assert ticker.wait(10.005) == pytest.approx(0.015)
    ticker.tick(10.02)  # on time
    ticker.tick(10.1)  # tick 2 was due at 10.04: 60 ms late, caught up at once
    assert ticker.late == 1 and ticker.wait(10.1) == 0.0  # tick 3 (due 10.06) is due now
    ticker.tick(10.1)  # 40 ms late, more than a tick: counted too
    ticker.tick(10.1)  # tick 4, due 10.08: 20 ms late, within a tick
    assert (ticker.ticks, ticker.late) == (5, 2)
    assert ticker.wait(10.1) == pytest.approx(0.0)  # tick 5 due at 10.10: the clock holds


# ------------------------------------------------------------------ a game, tick by tick
def played_like(trace_path: Path, session: PlaySession) -> None:
    """Play ``session`` with a recorded trace's keys, tick by tick, as a page would."""
    trace = read_trace(trace_path)
    names = {(-1, "left"), (1, "right")}
    for t in range(session.game.max_ticks):
        move, bend = int(trace.move[t]), int(trace.bend[t])
        session.hold([name for sign, name in names if sign == move] +
                     (["up"] if bend == 1 else ["down"] if bend == -1 else []))
        if t == trace.release_tick:
            session.release()
        session.step()


def test_a_session_saves_a_human_trace_that_replays_to_the_outcome_it_shows(runner, tmp_path):
    session = PlaySession(STRAIGHT, 20.0, tmp_path, "p1", "do most of the work")
    session.hold(["left", "right", "up"])
    assert (session.action().move, session.action().bend) == (0, 1)  # opposites cancel
    played_like(BUSY, session)
    frame = session.frame()
    assert frame["outcome"] == "won" and len(frame["robot"]) == 3 * 16 and len(frame["u"]) == 16
    saved = session.save(True, Ticker(0.0, session.cfg.control_dt))
    info = json.loads(runner.invoke(app, ["info", str(saved), "--json"]).stdout)
    summary, played = info["summary"], info["meta"]["played"]
    assert summary["producer"] == "human" and summary["outcome"] == "won"
    assert summary["partner"] == "baseline:straight" and summary["player"] == "p1"
    assert played["instruction"] == "do most of the work" and played["finished"]
    replay = runner.invoke(app, ["replay", "--baseline", "straight", "--trace", str(saved),
                                 "--json"])
    assert json.loads(replay.stdout)["outcome"] == "won"
    assert (read_trace(saved).move == read_trace(BUSY).move[:1200]).all()


def test_the_partners_are_the_baselines_and_the_evolved_runs_of_a_folder(tmp_path, runner):
    (tmp_path / "junk.h5").write_text("not an artefact")
    run = tmp_path / "tiny.h5"
    args = ["evolve", "--trace", str(ROOT / "traces" / "low.h5"), "--weights-dir",
            str(ROOT / "tests" / "golden"), "--evaluations", "1", "--out", str(run), "--quiet"]
    assert runner.invoke(app, args).exit_code == 0
    ids = [p.id for p in partners_in(tmp_path)]
    assert ids == ["baseline:straight", "baseline:wave", "robot:tiny"]


# ------------------------------------------------------------------ the app
def settings_in(folder: Path, **extra) -> ServeSettings:
    return ServeSettings(**{"out_dir": folder, "partners": partners_in(None), "seconds": 2.0,
                            "countdown_s": 0, **extra})


ORIGIN = {"origin": "http://testserver"}


def game_over_websocket(client: TestClient, path: str = "/ws") -> list[dict]:
    """Start a game beside straight and play it to its end, answering pings and sending a
    bad message; every message received."""
    received = []
    with client.websocket_connect(path, headers=ORIGIN) as ws:
        received.append(ws.receive_json())
        ws.send_text(json.dumps({"type": "start", "partner": "baseline:straight"}))
        ws.send_text('{"type": "keys", "held": ["left"], "file": "../x"}')  # dropped
        ws.send_text(json.dumps({"type": "keys", "held": ["left"]}))
        while (message := ws.receive_json())["type"] != "over":
            received.append(message)
            if message["type"] == "ping":
                ws.send_text(json.dumps({"type": "pong", "id": message["id"]}))
        received.append(message)
    return received


def test_a_game_over_the_websocket_is_played_by_the_server_and_saved(tmp_path):
    settings = settings_in(tmp_path)
    with TestClient(make_app(settings)) as client:
        assert "coconut dance" in client.get("/").text
        assert client.get("/static/play.js").status_code == 200
        assert [p["id"] for p in client.get("/api/partners").json()["partners"]] == [
            "baseline:straight", "baseline:wave"]
        received = game_over_websocket(client)
    kinds = [m["type"] for m in received]
    assert kinds[0] == "hello" and kinds[1] == "world" and kinds[-1] == "over"
    assert kinds.count("frame") == 120 and "ping" in kinds
    assert [m["tick"] for m in received if m["type"] == "frame"] == list(range(1, 121))
    over = received[-1]
    assert over["ticks"] == 120 and over["saved"] == settings.games_saved[0].name
    played = read_artefact(settings.games_saved[0]).meta["played"]
    assert played["finished"] and played["dropped_messages"] == 1
    assert played["round_trip_ms"]["count"] >= 1 and played["player"] == received[0]["player"]
    assert (read_trace(settings.games_saved[0]).move == -1).any()  # the left key, held


def test_a_dropped_connection_keeps_its_game_marked_unfinished(tmp_path):
    settings = settings_in(tmp_path, seconds=30.0)
    with TestClient(make_app(settings)) as client:
        with client.websocket_connect("/ws", headers=ORIGIN) as ws:
            ws.receive_json()
            ws.send_text(json.dumps({"type": "start", "partner": "baseline:wave"}))
            while ws.receive_json().get("tick", 0) < 30:
                pass
        deadline = time.monotonic() + 10
        while not settings.games_saved and time.monotonic() < deadline:
            time.sleep(0.05)
    played = read_artefact(settings.games_saved[0]).meta["played"]
    assert not played["finished"] and played["partner"] == "baseline:wave"
    assert 30 <= played["ticks_played"] < 1800


def test_a_websocket_from_another_origin_or_without_one_is_refused(tmp_path):
    with TestClient(make_app(settings_in(tmp_path))) as client:
        for headers in ({"origin": "http://evil.example"}, {}):
            with pytest.raises(WebSocketDisconnect) as refused:
                with client.websocket_connect("/ws", headers=headers) as ws:
                    ws.receive_json()
            assert refused.value.code == 1008


def test_with_a_token_every_request_and_websocket_must_carry_it(tmp_path):
    settings = settings_in(tmp_path, token="s3cret")
    with TestClient(make_app(settings)) as client:
        for path in ("/", "/static/play.js", "/api/partners", "/?token=wrong"):
            assert client.get(path).status_code == 403, path
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect("/ws", headers=ORIGIN) as ws:
                ws.receive_json()
        page = client.get("/?token=s3cret")
        assert page.status_code == 200 and page.cookies.get("anc_token") == "s3cret"
        assert client.get("/static/play.js").status_code == 200  # the cookie carries it
        assert game_over_websocket(client)[-1]["type"] == "over"


@pytest.mark.parametrize("path", [
    "/static/../../../../etc/passwd", "/static/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
    "/static/..%2f..%2f..%2f..%2fetc%2fpasswd", "/static/%252e%252e/etc/passwd",
    "/static//etc/passwd", "/static/..\\..\\etc\\passwd", "/../../etc/passwd"])
def test_no_url_reads_a_file_outside_the_servers_own(tmp_path, path):
    with TestClient(make_app(settings_in(tmp_path))) as client:
        response = client.get(path)
    assert response.status_code in (400, 404) and "root:" not in response.text


# ------------------------------------------------------------------ starting the server
@pytest.mark.parametrize(("extra", "said"), [
    (["--out-dir", "/proc/anc-nope/games"], "--out-dir /proc/anc-nope/games: cannot be written"),
    (["--robots", "/nonexistent-folder"], "--robots /nonexistent-folder: not a folder"),
    (["--baseline", "dancer"], "--baseline must be one of straight, wave"),
    (["--controller", str(ROOT / "traces" / "low.h5")], "is not an evolution artefact"),
    (["--controller", "/nonexistent.h5"], "/nonexistent.h5: no such file"),
    (["--baseline", "wave", "--controller", str(BUSY)], "not both"),
])
def test_bad_serve_options_are_one_line_before_the_server_starts(runner, tmp_path, extra, said):
    line = one_error_line(runner.invoke(app, ["serve", "--port", "0",
                                              "--out-dir", str(tmp_path / "g"), *extra]))
    assert said in line


def test_a_port_in_use_is_one_line(runner, tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        line = one_error_line(runner.invoke(app, ["serve", "--port", str(port), "--out-dir",
                                                  str(tmp_path)]))
    assert f"--port {port}: Address already in use" in line


def test_another_address_than_loopback_gets_a_token(tmp_path):
    assert prepare(tmp_path, None, None, None, "0.0.0.0", 20.0, "").token
    assert prepare(tmp_path, None, None, None, "127.0.0.1", 20.0, "").token is None


def started_server(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, str]:
    """``anc serve`` in its own process; (the process, the URL it printed)."""
    process = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                                "--out-dir", str(tmp_path / "games"), *extra],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    assert line.startswith("anc serve: playing at "), (line, process.stderr.read())
    return process, line.split()[4]


def test_a_server_on_every_address_refuses_a_request_without_its_token(tmp_path):
    process, url = started_server(tmp_path, "--host", "0.0.0.0")
    try:
        token = url.split("?token=")[1]
        port = url.split(":")[2].split("/")[0]
        local = f"http://127.0.0.1:{port}/"  # (the test only ever talks to loopback)
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(local, timeout=10)
        assert refused.value.code == 403
        with urllib.request.urlopen(f"{local}?token={token}", timeout=10) as page:
            assert page.status == 200
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=30)


def served_game(url: str, partner: str, until, then=None) -> dict:
    """Play on the server at ``url`` beside ``partner`` until a message satisfies
    ``until``; ``then()`` is called there, and the rest read to the connection's end when it
    is given. The message that satisfied ``until``."""
    import asyncio

    import websockets

    async def play() -> dict:
        ws_url = url.replace("http://", "ws://") + "ws"
        async with websockets.connect(ws_url, origin=url.rstrip("/")) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "start", "partner": partner}))
            while not until(message := json.loads(await ws.recv())):
                pass
            if then is not None:
                then()
                try:
                    while True:
                        await ws.recv()
                except websockets.ConnectionClosed:
                    pass
            return message

    return asyncio.run(play())


def test_sigterm_mid_game_saves_the_game_unfinished_and_stops_in_one_line(tmp_path):
    process, url = started_server(tmp_path, "--seconds", "60")
    served_game(url, "baseline:straight", lambda m: m.get("tick", 0) >= 20,
                lambda: process.send_signal(signal.SIGTERM))
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 143 and stderr.strip().endswith("terminated (SIGTERM)")
    games = sorted((tmp_path / "games").glob("*.h5"))
    assert len(games) == 1 and not read_artefact(games[0]).meta["played"]["finished"]
    assert not list((tmp_path / "games").glob("*.tmp"))
    assert os.path.getsize(games[0]) > 0


def test_the_replay_page_plays_the_games_and_trajectories_the_server_lists(runner, tmp_path):
    robots = tmp_path / "robots"
    trajectory = robots / "replay-wave.h5"
    assert runner.invoke(app, ["replay", "--baseline", "wave", "--trace",
                               str(ROOT / "traces" / "low.h5"), "--out", str(trajectory),
                               "--quiet"]).exit_code == 0
    settings = settings_in(tmp_path / "games", robots=robots)
    settings.out_dir.mkdir()
    with TestClient(make_app(settings)) as client:
        game_over_websocket(client)
        assert "Replays" in client.get("/replay").text
        listed = {r["id"]: r for r in client.get("/api/recordings").json()["recordings"]}
        game = f"games:{settings.games_saved[0].name}"
        assert set(listed) == {"robots:replay-wave.h5", game}
        assert listed[game]["kind"] == "trace" and listed[game]["partner"] == "baseline:straight"
        played = client.get(f"/api/recordings/{game}").json()
        assert len(played["t"]) == 120 and len(played["robot"][0]) == 48
        assert played["series"]["flop5_state"] is None  # a baseline: no controller state
        drawn = client.get("/api/recordings/robots:replay-wave.h5").json()
        stored = read_artefact(trajectory)
        assert drawn["ball"][-1] == [round(v, 4) for v in stored["ball/position"][-1]]
        for key in ("games:../../etc/passwd", "robots:%2e%2e%2fetc%2fpasswd", "junk"):
            assert client.get(f"/api/recordings/{key}").status_code == 404


def test_sigkill_loses_no_finished_game(tmp_path):
    process, url = started_server(tmp_path, "--seconds", "2")
    over = served_game(url, "baseline:wave", lambda m: m["type"] == "over")
    process.kill()  # SIGKILL: no handler runs
    process.wait(timeout=30)
    saved = tmp_path / "games" / over["saved"]
    assert read_artefact(saved).meta["played"]["finished"]  # on disk before it was shown
    assert read_trace(saved).ticks == 120
