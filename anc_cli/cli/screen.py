"""The world live in the terminal (rich): ``anc replay --view`` and the interactive recorder.

The picture is the library's Braille canvas (:mod:`anc_cli.view.canvas`), coloured by layer, with a
status line under it. Frames are paced to the world's clock (times ``speed``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

from rich.console import Console, Group
from rich.live import Live
from rich.text import Text

from anc_cli.config import WorldConfig
from anc_cli.sim.episode import Controller
from anc_cli.sim.game import SQUEEZE_RANGE, squeeze_word
from anc_cli.sim.world import World, default_ball_start
from anc_cli.stages.record import LiveGame, play_live
from anc_cli.view.canvas import Cell, draw_scene
from anc_cli.view.keys import HeldKeys
from anc_cli.view.scene import Box, Scene, scene_at, view_box, world_scene
from anc_cli.view.terminal import keys_from_terminal

STYLES = ("", "grey50", "bold blue", "bold red", "bold yellow")  # by canvas layer
LEGEND = "[red]robot[/red]  [blue]human wall[/blue]  [yellow]ball[/yellow]"


def picture(cells: list[list[Cell]]) -> Text:
    """Canvas cells as coloured text."""
    text = Text(no_wrap=True, overflow="crop")
    for r, row in enumerate(cells):
        if r:
            text.append("\n")
        for cell in row:
            text.append(cell.char, STYLES[cell.layer] if cell.char != " " else "")
    return text


def canvas_size(console: Console, box: Box, status_lines: int = 5) -> tuple[int, int]:
    """Columns and rows of a picture of ``box`` that fits the terminal, dots about square."""
    rows = max(8, min(console.size.height - status_lines - 1, 60))
    cols = round(rows * 2 * box.width / box.height)  # a cell: 2 x 4 dots, twice as tall as wide
    cols = max(10, min(cols, console.size.width - 1))
    return cols, rows


class LiveView:
    """A rich Live region showing one scene and a status line at a time."""

    def __init__(self, live: Live, box: Box, cols: int, rows: int) -> None:
        self.live, self.box, self.cols, self.rows = live, box, cols, rows

    def show(self, scene: Scene, status: str) -> None:
        cells = draw_scene(scene, self.box, self.cols, self.rows)
        self.live.update(Group(picture(cells), Text.from_markup(status), Text.from_markup(LEGEND)),
                         refresh=True)


@contextmanager
def live_view(box: Box, console: Console | None = None) -> Iterator[LiveView]:
    """A live view on ``console`` (stderr by default, so stdout stays for results)."""
    console = console or Console(stderr=True)
    cols, rows = canvas_size(console, box)
    with Live(console=console, auto_refresh=False, transient=False,
              vertical_overflow="crop") as live:
        yield LiveView(live, box, cols, rows)


def play(scenes: Iterable[tuple[Scene, str]], box: Box, speed: float = 1.0,
         console: Console | None = None) -> None:
    """Show each (scene, status) at its scene time divided by ``speed``, in real time."""
    start = time.monotonic()
    with live_view(box, console) as view:
        first: float | None = None
        for scene, status in scenes:
            first = scene.time if first is None else first
            delay = (scene.time - first) / speed - (time.monotonic() - start)
            if delay > 0:
                time.sleep(delay)
            view.show(scene, status)


BEHAVIOURS = {-1: "-", 0: "1 default", 1: "2 hold", 2: "3 wave", 3: "4 hold", 4: "5 hold"}
COMMANDS = {-1: "-", 0: "left", 1: "stop", 2: "right"}


def trajectory_status(arrays: dict, t: int, outcome: str | None) -> str:
    """The status line of a replay at tick ``t``: time, ball height, behaviour, command."""
    line = (f"t {arrays['time'][t]:6.2f} s   ball {arrays['ball/position'][t][1]:5.2f} m")
    if "controller/behaviour" in arrays:
        line += (f"   5-flop {BEHAVIOURS[int(arrays['controller/behaviour'][t])]}"
                 f"   3-flop {COMMANDS[int(arrays['controller/command'][t])]}")
    if t == len(arrays["time"]) - 1:
        line += f"   [bold]{outcome or 'time up'}[/bold]"
    return line


def play_trajectory(arrays: dict, cfg: WorldConfig, outcome: str | None, speed: float = 1.0,
                    fps: float = 30.0) -> None:
    """Play a recorded trajectory in the terminal at ``speed`` times real time."""
    ticks = len(arrays["time"])
    every = max(1, round(speed / (fps * cfg.control_dt)))
    frames = [*range(0, ticks, every)]
    if frames[-1] != ticks - 1:
        frames.append(ticks - 1)
    scenes = ((scene_at(arrays, t, cfg), trajectory_status(arrays, t, outcome))
              for t in frames)
    play(scenes, view_box(cfg), speed)


KEYS_HELP = ("[dim]<- -> a d: wall in/out   up down w s: roll the bulge   space: release"
             "   p: pause   q: save, quit[/dim]")
ARROW_NAMES = {"left": "<-", "right": "->", "up": "up", "down": "down"}


def live_status(game: LiveGame, held: set[str], paused: bool) -> str:
    """The recorder's status line: time, ball height, outcome, keys held, and the keys."""
    world = game.world
    total = game.max_ticks * world.cfg.control_dt
    state = "[bold]PAUSED (p)[/bold]" if paused else (
        "ball held: press space" if not world.released else "")
    if game.end is not None:
        decided = game.end.tick * world.cfg.control_dt
        state = f"[bold]{game.end.outcome.upper()}[/bold] at {decided:.1f} s (play on or q)"
    keys = " ".join(ARROW_NAMES[k] for k in sorted(held)) or "-"
    wall = world.wall_state()
    bulge = (f"bulge at joint {wall['bulge_center'] + 1:4.1f} of {world.cfg.wall_joints} "
             f"({wall['bulge_center'] * world.cfg.segment_length:4.2f} m) "
             f"{wall['bulge_size']:4.0%}" if wall["bulge_size"] > 0.01 else
             "bulge -                          ")
    word = squeeze_word(wall["compression"])
    colour = {"in range": "green", "shallow": "yellow", "deep": "red"}[word]
    low, high = (100 * v for v in SQUEEZE_RANGE)
    squeeze = (f"squeeze {100 * wall['compression']:4.1f} cm [{colour}]{word}[/{colour}] "
               f"({low:.1f}-{high:.0f} cm)")
    return (f"t {world.time:5.1f} / {total:.0f} s   ball {world.ball_position()[1]:4.2f} m   "
            f"{state}\n{bulge}   {squeeze}   keys {keys}\n{KEYS_HELP}")


def record_live(robot: Controller, cfg: WorldConfig, seconds: float,
                held: HeldKeys | None = None) -> tuple[LiveGame, str]:
    """Play a game in this terminal beside ``robot`` for up to ``seconds`` (keys held as
    ``held`` times them); the game and why it ended (time or quit). The terminal's settings
    are restored whatever happens."""
    world = World(cfg, default_ball_start(cfg))
    game = LiveGame(world, robot, round(seconds / cfg.control_dt))
    with keys_from_terminal(sys.stdin.fileno()) as keyboard, live_view(view_box(cfg)) as view:

        def show(game: LiveGame, held: set[str], paused: bool) -> None:
            view.show(world_scene(game.world), live_status(game, held, paused))

        ended_by = play_live(game, keyboard, show, held=held)
    return game, ended_by
