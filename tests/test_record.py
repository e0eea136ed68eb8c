"""Interactive ``anc record``: keys, the live loop, and a real game played through a pty."""

from __future__ import annotations

import os
import pty
import re
import select
import signal
import sys
import termios
import time
from pathlib import Path

import numpy as np
import pytest

from anc_cli.cli import app
from anc_cli.config import WorldConfig
from anc_cli.sim.baselines import Straight
from anc_cli.sim.world import World, default_ball_start
from anc_cli.stages.record import LiveGame, play_live
from anc_cli.store.format import read_artefact
from anc_cli.view.keys import HeldKeys, decode
from anc_cli.view.terminal import keys_from_terminal

ANC = Path(sys.executable).with_name("anc")
LEFT, RIGHT, UP = b"\x1b[D", b"\x1b[C", b"\x1b[A"


def test_decode_arrows_letters_and_a_cut_escape():
    keys, rest = decode(LEFT + b"W" + b" " + b"\x1bOB" + b"xq" + b"\x1b[")
    assert keys == ["left", "up", "release", "down", "quit"] and rest == b"\x1b["
    assert decode(rest + b"C") == (["right"], b"")


def test_a_key_is_held_while_it_repeats_and_released_when_repeats_stop():
    held = HeldKeys(first_gap=0.6, repeat_gap=0.15)
    held.press("left", 0.0)
    assert held.held(0.5) == {"left"}  # before the autorepeat delay ends
    for t in np.arange(0.5, 2.0, 0.033):  # autorepeat at 30 Hz
        held.press("left", t)
        assert held.held(t + 0.1) == {"left"}
    assert held.held(2.2) == set()  # 0.15 s after the last repeat
    assert held.held(0.3) == {"left"} and held.action(0.3).move == -1


def test_the_last_of_two_opposite_keys_wins():
    held = HeldKeys()
    held.press("left", 0.0)
    held.press("right", 0.1)
    held.press("up", 0.1)
    assert held.held(0.2) == {"right", "up"}
    action = held.action(0.2)
    assert (action.move, action.bend) == (1, 1)


class ScriptClock:
    """A clock that moves only when slept."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += seconds


class ScriptKeyboard:
    """Keys at given times, read from the clock."""

    def __init__(self, clock: ScriptClock, script: list[tuple[float, str]]) -> None:
        self.clock, self.script = clock, sorted(script)

    def poll(self) -> list[str]:
        due = [k for t, k in self.script if t <= self.clock.t]
        self.script = [(t, k) for t, k in self.script if t > self.clock.t]
        return due


def scripted_game(script: list[tuple[float, str]], seconds: float = 3.0):
    cfg = WorldConfig()
    game = LiveGame(World(cfg, default_ball_start(cfg)), Straight(cfg), round(seconds * 60))
    clock = ScriptClock()
    frames = []
    ended = play_live(game, ScriptKeyboard(clock, script), lambda g, h, p: frames.append(p),
                      clock=clock)
    return game, ended, frames


def test_play_live_keeps_time_pauses_and_quits():
    repeats = [(0.2 + i / 30, "left") for i in range(30)]  # left held 1 s
    game, ended, frames = scripted_game([*repeats, (1.5, "release"), (1.7, "pause"),
                                         (2.7, "pause"), (3.0, "quit")], seconds=10)
    trace = game.trace()
    assert ended == "quit"
    assert abs(trace.release_tick - 90) <= 1  # 1.5 s at 60 Hz
    moved = np.flatnonzero(trace.move == -1)
    assert abs(moved[0] - 12) <= 1 and 65 <= len(moved) <= 72  # 0.2 s; 1 s + the release gap
    assert trace.ticks == pytest.approx(60 * (3.0 - 1.0), abs=2)  # the pause took no ticks
    assert any(frames)  # paused frames were shown


def test_play_live_ends_when_the_time_is_up():
    game, ended, _ = scripted_game([], seconds=1.0)
    assert ended == "time" and game.trace().ticks == 60


def test_record_needs_a_terminal(runner, tmp_path):
    result = runner.invoke(app, ["record", "--out", str(tmp_path / "t.h5")])
    assert result.exit_code == 2
    assert "terminal" in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "t.h5").exists()


def test_record_refuses_two_robots(runner, tmp_path):
    result = runner.invoke(app, ["record", "--controller", "x.h5", "--baseline", "wave",
                                 "--out", str(tmp_path / "t.h5")])
    assert result.exit_code == 2 and "not both" in result.output


class Pty:
    """A command on a pseudo-terminal; everything it prints is kept."""

    def __init__(self, args: list[str]) -> None:
        self.pid, self.fd = pty.fork()
        if self.pid == 0:
            os.environ.update(COLUMNS="100", LINES="40", TERM="xterm-256color")
            os.execv(args[0], args)
        self.screen = bytearray()

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            if select.select([self.fd], [], [], min(left, 0.01))[0]:
                try:
                    self.screen.extend(os.read(self.fd, 65536))
                except OSError:
                    return

    def finish(self, timeout: float = 20.0) -> int:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump(0.1)
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.pump(0.1)
                return os.waitstatus_to_exitcode(status)
        os.kill(self.pid, 9)
        raise AssertionError("the command did not end")

    def restored(self) -> bool:
        """Echo and line mode are back on the terminal."""
        lflag = termios.tcgetattr(self.fd)[3]
        return bool(lflag & termios.ECHO) and bool(lflag & termios.ICANON)


def wait_for(term: Pty, text: str, seconds: float = 20.0) -> None:
    end = time.monotonic() + seconds
    while text.encode() not in term.screen:
        assert time.monotonic() < end, f"'{text}' never appeared"
        term.pump(0.05)


GAME_TIME = re.compile(rb"t +([0-9]+\.[0-9]) / ")  # the status line's game clock, s


def game_seconds(term: Pty) -> float:
    """The game time the recorder last showed, s (0 before its first status line)."""
    shown = GAME_TIME.findall(term.screen)
    return float(shown[-1]) if shown else 0.0


def play_for(term: Pty, seconds: float, key: bytes | None = None, limit: float = 60.0) -> None:
    """Let ``seconds`` of the game's own time pass, as its status line counts them, sending
    ``key`` as a terminal's autorepeat does (every 33 ms) if given: driven by the game's
    ticks, a stalled recorder or a slow machine stretches the wait instead of cutting the
    hold short. ``limit`` wall seconds at most."""
    start, end = game_seconds(term), time.monotonic() + limit
    while game_seconds(term) < start + seconds - 1e-9:
        assert time.monotonic() < end, f"the game clock stopped at {game_seconds(term)} s"
        if key is not None:
            os.write(term.fd, key)
        term.pump(0.033)


def test_a_game_played_in_a_pty_is_recorded_and_replays_exactly(tmp_path, runner):
    out = tmp_path / "mine.h5"
    # a key stays held 0.4 s after its last repeat: the test process may stall that long
    term = Pty([str(ANC), "record", "--seconds", "30", "--out", str(out), "--json",
                "--repeat-hold", "0.4"])
    wait_for(term, "press space")
    play_for(term, 1.2, LEFT)  # move the wall in, for 1.2 s of game time
    play_for(term, 0.8)
    os.write(term.fd, b" ")  # release the ball
    play_for(term, 0.8)
    play_for(term, 1.0, UP)  # roll the bulge up
    play_for(term, 0.6)
    os.write(term.fd, b"q")
    assert term.finish() == 0, term.screen.decode(errors="replace")[-2000:]
    assert term.restored()
    screen = term.screen.decode(errors="replace")
    assert sum(0x2800 < ord(c) <= 0x28FF for c in screen) > 100 and "ball" in screen

    summary = __import__("json").loads(screen[screen.rindex('{"controller"'):].splitlines()[0])
    trace = read_artefact(out)
    move, bend = trace["actions/move"], trace["actions/bend"]
    release = trace.meta["release_tick"]
    left, up = np.flatnonzero(move == -1), np.flatnonzero(bend == 1)
    # 1.2 s and 1.0 s of game time at 60 Hz (the clock shown to 0.1 s), + the 0.4 s tail
    assert 66 <= len(left) <= 72 + 6 + 24 and 54 <= len(up) <= 60 + 6 + 24
    assert left[-1] < release < up[0]  # in the order sent
    assert np.all(move[left[0]:left[-1] + 1] == -1) and np.all(bend[up[0]:up[-1] + 1] == 1)
    assert not np.any(move == 1) and not np.any(bend == -1)
    assert trace.meta["producer"] == "human" and summary["ticks"] == len(move)

    replayed = tmp_path / "replayed.h5"
    result = runner.invoke(app, ["replay", "--baseline", "straight", "--trace", str(out),
                                 "--out", str(replayed), "-q"])
    assert result.exit_code == 0, result.output
    ball = read_artefact(replayed)["ball/position"][-1]
    assert ball.tolist() == summary["game"]["ball_m"]  # exactly the live game's


def test_ctrl_c_restores_the_terminal_and_writes_nothing(tmp_path):
    out = tmp_path / "mine.h5"
    term = Pty([str(ANC), "record", "--seconds", "30", "--out", str(out)])
    wait_for(term, "press space")
    os.write(term.fd, b"\x03")
    assert term.finish() == 130
    assert term.restored() and not out.exists()
    assert "interrupted" in term.screen.decode(errors="replace")


def test_ctrl_c_marks_the_keyboard_and_the_next_poll_raises():
    """In the game loop, not wherever the signal lands (a destructor would swallow it)."""
    master, slave = pty.openpty()
    try:
        before = signal.getsignal(signal.SIGINT)
        with keys_from_terminal(slave) as keyboard:
            assert not termios.tcgetattr(slave)[3] & termios.ICANON
            os.write(master, b"a")
            assert keyboard.poll() == ["left"]
            signal.raise_signal(signal.SIGINT)  # marks, raises nothing here
            assert keyboard.interrupted
            with pytest.raises(KeyboardInterrupt):
                keyboard.poll()
        assert signal.getsignal(signal.SIGINT) is before
        assert termios.tcgetattr(slave)[3] & termios.ICANON
    finally:
        os.close(master)
        os.close(slave)


def test_the_status_line_says_where_the_squeeze_and_the_bulge_are():
    """The squeeze against the range a straight robot holds the ball in (1.2-6 cm), and the
    bulge's joint on the wall."""
    from anc_cli.cli.screen import live_status
    from anc_cli.sim.baselines import Straight
    from anc_cli.sim.game import SQUEEZE_RANGE, squeeze_word
    from anc_cli.sim.wall import HumanAction
    from anc_cli.sim.world import World, default_ball_start
    from anc_cli.stages.record import LiveGame

    assert [squeeze_word(c) for c in (0.005, 0.03, 0.1)] == ["shallow", "in range", "deep"]
    assert squeeze_word(SQUEEZE_RANGE[0]) == squeeze_word(SQUEEZE_RANGE[1]) == "in range"
    cfg = WorldConfig()
    world = World(cfg, default_ball_start(cfg))
    game = LiveGame(world, Straight(cfg), 600)
    assert "shallow" in live_status(game, set(), False)
    words = []
    for _ in range(90):  # move in until the foot is pushed back, bending the wall
        game.step(HumanAction(move=-1, bend=1), False)
        words.append(squeeze_word(world.foot.compression(cfg)))
    status = live_status(game, {"left", "up"}, False)
    assert "in range" in words and "bulge at joint" in status and "cm" in status


def test_the_hold_times_are_options_with_bounds(runner, tmp_path):
    """--tap-hold and --repeat-hold reach the recorder (checked before the terminal is)."""
    from anc_cli.view.keys import HeldKeys

    short = HeldKeys(first_gap=0.2, repeat_gap=0.05)
    short.press("left", 0.0)
    assert short.held(0.19) == {"left"} and short.held(0.21) == set()
    for option, value in (("--tap-hold", "5"), ("--repeat-hold", "0")):
        result = runner.invoke(app, ["record", option, value, "--out", str(tmp_path / "t.h5")])
        assert result.exit_code == 2 and option in result.output
    assert not (tmp_path / "t.h5").exists()


def test_a_game_beside_an_evolved_robot_replays_exactly(tmp_path, runner):
    """Issue 20, item 7: ``record --controller`` plays beside the evolved robot with its
    evaluation's noise; replaying the recorded trace with that run gives the live game's ball,
    to the bit."""
    from tests.test_evolve import GOLDEN, ROOT, evolve_args

    evolved = tmp_path / "evolved.h5"
    result = runner.invoke(app, evolve_args(ROOT / "traces" / "low.h5", evolved,
                                            "--evaluations", "2", "--workers", "1"))
    assert result.exit_code == 0, result.output
    out = tmp_path / "beside.h5"
    term = Pty([str(ANC), "record", "--controller", str(evolved), "--seconds", "6", "--out",
                str(out), "--json"])
    wait_for(term, "press space")
    play_for(term, 0.6, LEFT)
    os.write(term.fd, b" ")  # release the ball
    play_for(term, 1.5)
    os.write(term.fd, b"q")
    assert term.finish() == 0, term.screen.decode(errors="replace")[-2000:]
    screen = term.screen.decode(errors="replace")
    summary = __import__("json").loads(screen[screen.rindex('{"controller"'):].splitlines()[0])
    assert summary["controller"] == f"anc:{evolved}"
    assert read_artefact(out).meta["release_tick"] is not None
    replayed = tmp_path / "replayed.h5"
    result = runner.invoke(app, ["replay", str(evolved), "--trace", str(out), "--weights-dir",
                                 str(GOLDEN), "--out", str(replayed), "-q"])
    assert result.exit_code == 0, result.output
    assert read_artefact(replayed)["ball/position"][-1].tolist() == summary["game"]["ball_m"]
