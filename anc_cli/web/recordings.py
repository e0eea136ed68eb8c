"""What ``/replay`` plays: the trajectory artefacts of ``--robots`` and the games (trace
artefacts) of ``--out-dir``, each as the frames the page draws and the controller's series.

A recording is named by an id from :func:`listing` (``robots:NAME`` or ``games:NAME``, looked
up in the server's own listing of its two folders: nothing the page sends names a path). A
trajectory is drawn from its datasets; a game is replayed beside the partner it records, by the
tick loop every replay uses, so the page shows what the game was.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.config import WorldConfig, from_dict
from anc_cli.sim.baselines import make_baseline
from anc_cli.sim.episode import play_trace
from anc_cli.stages.replay import TrajectoryRecorder, evolved_robot
from anc_cli.store.format import Artefact, read_artefact, read_header
from anc_cli.store.trace import read_trace
from anc_cli.view.scene import view_box

MAX_FILES = 500  # a folder's recordings listed at the most


def listing(robots: Path | None, games: Path) -> dict[str, Path]:
    """Every recording the page may ask for: id -> file (trajectories and traces only)."""
    found: dict[str, Path] = {}
    for prefix, folder, kinds in (("robots", robots, ("trajectory",)),
                                  ("games", games, ("trajectory", "trace"))):
        if folder is None or not folder.is_dir():
            continue
        for path in sorted(folder.glob("*.h5"))[:MAX_FILES]:
            try:
                kind = read_header(path)["anc_kind"]
            except Exception:  # not an artefact: not listed  # noqa: BLE001
                continue
            if kind in kinds:
                found[f"{prefix}:{path.name}"] = path
    return found


def describe(found: dict[str, Path]) -> list[dict[str, Any]]:
    """The listing for the page: each id, its file's name and kind, and a game's outcome."""
    rows = []
    for key, path in found.items():
        header = read_header(path)
        summary = header["summary"]
        rows.append({"id": key, "name": path.name, "kind": header["anc_kind"],
                     "outcome": summary.get("outcome"), "partner": summary.get("partner")})
    return rows


def recording(path: Path) -> dict[str, Any]:
    """The frames and series of one recording (ArtefactError for a bad file)."""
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
    robot = played.get("partner_artefact")
    if robot:
        controller = evolved_robot(Path(robot)).controller()
    else:
        name = str(played.get("partner", "baseline:straight")).split(":", 1)[-1]
        controller = make_baseline(name if name in ("straight", "wave") else "straight",
                                   trace.world)
    recorder = TrajectoryRecorder(controller)
    play_trace(trace, controller, on_tick=recorder)
    return recorder.arrays(), trace.world


def _frames(arrays: dict[str, np.ndarray], cfg: WorldConfig) -> dict[str, Any]:
    box = view_box(cfg)
    ticks = len(arrays["time"])
    flop5 = arrays.get("controller/flop5")
    command = arrays.get("controller/command")
    return {
        "world": {"box": [box.x0, box.x1, box.y0, box.y1], "ball_radius": cfg.ball_radius,
                  "segment_width": cfg.segment_width, "segment_length": cfg.segment_length,
                  "exit_height": (cfg.n_joints + 1) * cfg.segment_length, "dt": cfg.control_dt,
                  "seconds": ticks * cfg.control_dt},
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
