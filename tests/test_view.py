"""Pictures of the world: the Braille canvas, ``anc replay --gif`` and ``--view`` in a pty."""

from __future__ import annotations

import os
import pty
import select
import sys
from pathlib import Path

import numpy as np
from PIL import Image

from anc_cli.cli import app
from anc_cli.config import WorldConfig
from anc_cli.sim.world import World
from anc_cli.view.canvas import BALL, EMPTY, ROBOT, WALL, BrailleCanvas, draw_scene, plain_text
from anc_cli.view.scene import Box, segment_ends, view_box, world_scene

ANC = Path(sys.executable).with_name("anc")


def test_segment_ends_follow_the_angle():
    ends = segment_ends(np.array([[0.0, 0.05, 0.0], [1.0, 1.0, np.pi / 2]]), 0.1)
    assert np.allclose(ends[0], [[0.0, 0.0], [0.0, 0.1]])
    assert np.allclose(ends[1], [[1.05, 1.0], [0.95, 1.0]])  # turned a quarter to the left


def test_canvas_puts_a_dot_where_the_point_is():
    canvas = BrailleCanvas(Box(0.0, 1.0, 0.0, 1.0), cols=10, rows=5)
    canvas.line(np.array([0.01, 0.99]), np.array([0.01, 0.99]), ROBOT)  # top left dot
    cells = canvas.cells()
    assert cells[0][0].char == chr(0x2801) and cells[0][0].layer == ROBOT
    assert all(cell.char == " " and cell.layer == EMPTY for row in cells for cell in row[1:])


def test_the_ball_is_drawn_in_front_of_the_chains():
    world = World()
    cells = draw_scene(world_scene(world), view_box(world.cfg), cols=60, rows=30)
    layers = {cell.layer for row in cells for cell in row}
    assert {ROBOT, WALL, BALL} <= layers
    text = plain_text(cells).splitlines()
    assert len(text) == 30 and all(len(line) == 60 for line in text)
    ball_rows = [r for r, row in enumerate(cells) if any(c.layer == BALL for c in row)]
    box = view_box(world.cfg)
    centre_row = (box.y1 - world.ball_position()[1]) / box.height * 30
    assert min(ball_rows) < centre_row < max(ball_rows) + 1


def test_replay_writes_a_gif_headless(runner, short_trace, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    gif = tmp_path / "wave.gif"
    result = runner.invoke(app, ["replay", "--baseline", "wave", "--trace", str(short_trace),
                                 "--gif", str(gif), "--gif-fps", "10", "--quiet"])
    assert result.exit_code == 0, result.output
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames >= 10
        box = view_box(WorldConfig())
        assert image.size == (round(box.width * 200), round(box.height * 200))
    assert [p.name for p in tmp_path.iterdir()] == ["wave.gif"]  # no temporary file left


def test_view_needs_a_terminal(runner, short_trace):
    result = runner.invoke(app, ["replay", "--baseline", "wave", "--trace", str(short_trace),
                                 "--view"])
    assert result.exit_code == 2
    assert "terminal" in result.output and len(result.output.strip().splitlines()) == 1


def run_in_pty(args: list[str], timeout: float = 60.0) -> tuple[int, str]:
    """Run a command with a pseudo-terminal as its stdin, stdout and stderr."""
    pid, fd = pty.fork()
    if pid == 0:  # the child
        os.environ.update(COLUMNS="100", LINES="40", TERM="xterm-256color")
        os.execv(args[0], args)
    chunks = []
    while True:
        ready, _, _ = select.select([fd], [], [], timeout)
        if not ready:
            os.kill(pid, 9)
            break
        try:
            data = os.read(fd, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    _, status = os.waitpid(pid, 0)
    os.close(fd)
    return os.waitstatus_to_exitcode(status), b"".join(chunks).decode("utf-8", "replace")


def test_view_plays_in_a_pseudo_terminal(short_trace):
    code, screen = run_in_pty([str(ANC), "replay", "--baseline", "wave", "--trace",
                               str(short_trace), "--view", "--speed", "20", "--quiet"])
    assert code == 0, screen
    assert sum(0x2800 < ord(c) <= 0x28FF for c in screen) > 100  # Braille pictures were drawn
    assert "ball" in screen and "time up" in screen
    assert "\x1b[?25h" in screen  # the cursor is shown again at the end


def test_no_ball_replay_never_releases_and_reads_nothing(runner, short_trace, tmp_path):
    from anc_cli.store.format import read_artefact

    out = tmp_path / "idle.h5"
    result = runner.invoke(app, ["replay", "--baseline", "straight", "--trace", str(short_trace),
                                 "--no-ball", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    trajectory = read_artefact(out)
    assert trajectory.summary["release_tick"] is None and trajectory.summary["outcome"] is None
    assert len(trajectory["time"]) == 332  # the whole trace, no early end
    assert trajectory["robot/sensors"].max() == 0.0  # the ball is out of every sensor's reach
    assert trajectory.config["ball"] is False
