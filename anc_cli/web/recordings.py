"""What ``/replay`` plays: the trajectory artefacts of ``--robots`` and the games (trace
artefacts) of ``--out-dir``, each as the frames the page draws and the controller's series.

A recording is named by an id from :func:`listing` (``robots:NAME`` or ``games:NAME``, looked
up in the server's own listing of its two folders: nothing the page sends names a path). A
trajectory is drawn from its datasets; a game is replayed beside the robot it records as its
input (found by its sha256: a file at that path with other bytes is refused, never replayed),
by the tick loop every replay uses, so the page shows what the game was. The listing and each
recording's frames are kept while their files are unchanged (path, mtime, size): a page
asking again costs no second simulation.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.config import WorldConfig, from_dict
from anc_cli.sim.baselines import baseline_of, make_baseline
from anc_cli.sim.episode import play_trace
from anc_cli.stages.replay import TrajectoryRecorder, live_robot
from anc_cli.store.format import Artefact, InputRef, read_artefact, read_header
from anc_cli.store.inputs import locate
from anc_cli.store.trace import read_trace
from anc_cli.view.scene import frame_geometry

MAX_FILES = 500  # a folder's recordings listed at the most


def _stamp(path: Path) -> tuple[str, int, int] | None:
    """What says a file is unchanged: its path, mtime (ns) and size (None: gone)."""
    try:
        stat = path.stat()
    except OSError:
        return None
    return str(path), stat.st_mtime_ns, stat.st_size


@lru_cache(maxsize=4 * MAX_FILES)
def _entry(stamp: tuple[str, int, int]) -> tuple[str, dict[str, Any], tuple[InputRef, ...]] | None:
    """A file's kind, summary and robot inputs (a game's partner run), kept while it is
    unchanged (None: not an artefact)."""
    try:
        header = read_header(stamp[0])
    except Exception:  # not an artefact: not listed  # noqa: BLE001
        return None
    robots = tuple(InputRef(**ref) for ref in header["inputs"] if ref["kind"] == "evolution")
    return header["anc_kind"], header["summary"], robots


def listing(robots: Path | None, games: Path) -> dict[str, Path]:
    """Every recording the page may ask for: id -> file (trajectories and traces only)."""
    found: dict[str, Path] = {}
    for prefix, folder, kinds in (("robots", robots, ("trajectory",)),
                                  ("games", games, ("trajectory", "trace"))):
        if folder is None or not folder.is_dir():
            continue
        for path in sorted(folder.glob("*.h5"))[:MAX_FILES]:
            stamp = _stamp(path)
            entry = None if stamp is None else _entry(stamp)
            if entry is not None and entry[0] in kinds:
                found[f"{prefix}:{path.name}"] = path
    return found


def describe(found: dict[str, Path]) -> list[dict[str, Any]]:
    """The listing for the page: each id, its file's name and kind, and a game's outcome."""
    rows = []
    for key, path in found.items():
        stamp = _stamp(path)
        entry = None if stamp is None else _entry(stamp)
        if entry is None:  # (gone since it was listed)
            continue
        kind, summary, _ = entry
        rows.append({"id": key, "name": path.name, "kind": kind,
                     "outcome": summary.get("outcome"), "partner": summary.get("partner")})
    return rows


def recording(path: Path) -> dict[str, Any]:
    """The frames and series of one recording (ArtefactError for a bad file, or a game whose
    robot is no longer the one it was played beside), kept while the file is unchanged."""
    stamp = _stamp(path)
    entry = None if stamp is None else _entry(stamp)
    if entry is None:
        return _recording(path, stamp, None)  # (read_artefact says what is wrong)
    # the robot a game was played beside, found by its hash now (a changed file is refused)
    robot = locate(entry[2][0], path) if entry[2] else None
    return _recording(path, stamp, None if robot is None else _stamp(robot))


@lru_cache(maxsize=16)
def _recording(path: Path, stamp: tuple | None, robot: tuple | None) -> dict[str, Any]:
    """(Kept by the stamps of the recording and of the robot it is replayed beside.)"""
    artefact = read_artefact(path)
    if artefact.kind == "trace":
        arrays, world = _replayed_game(path, artefact)
    else:
        arrays, world = artefact.datasets, from_dict(WorldConfig, artefact.config["world"])
    return _frames(arrays, world)


def _replayed_game(path: Path, artefact: Artefact) -> tuple[dict[str, np.ndarray],
                                                              WorldConfig]:
    trace = read_trace(path)
    played = artefact.meta.get("played", {})
    robots = [ref for ref in artefact.inputs if ref.kind == "evolution"]
    if robots:  # found by its hash, beside the game too; another file there is refused
        controller = live_robot(locate(robots[0], path)).controller()
    elif played.get("partner_artefact"):  # (a game saved before games named their robot's
        # hash: beside the file at its path)
        controller = live_robot(Path(played["partner_artefact"])).controller()
    else:
        name = baseline_of(str(played.get("partner", ""))) or "straight"
        controller = make_baseline(name, trace.world)
    recorder = TrajectoryRecorder(controller)
    play_trace(trace, controller, on_tick=recorder)
    return recorder.arrays(), trace.world


def _frames(arrays: dict[str, np.ndarray], cfg: WorldConfig) -> dict[str, Any]:
    ticks = len(arrays["time"])
    flop5 = arrays.get("controller/flop5")
    command = arrays.get("controller/command")
    return {
        "world": {**frame_geometry(cfg), "seconds": ticks * cfg.control_dt},
        "t": np.round(arrays["time"], 3).tolist(),
        "robot": np.round(arrays["robot/poses"].reshape(ticks, -1), 4).tolist(),
        "wall": np.round(arrays["wall/poses"].reshape(ticks, -1), 4).tolist(),
        "ball": np.round(arrays["ball/position"], 4).tolist(),
        "u": np.round(arrays["robot/outputs"], 3).tolist(),
        "series": {"ball_height": np.round(arrays["ball/position"][:, 1], 4).tolist(),
                   "flop5_state": None if flop5 is None
                   else np.argmax(flop5, axis=1).astype(int).tolist(),
                   "flop3_command": None if command is None
                   else command.astype(int).tolist()},
    }
