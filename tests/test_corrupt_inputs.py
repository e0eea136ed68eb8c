"""A corrupt-input matrix: every kind of artefact (evolution, trace, weights, trajectory,
partners), damaged each way it can be (truncated, a NaN where values must be finite, a
required dataset missing, datasets of mismatched lengths, a schema from the future, another
kind in its place), read by every command that reads it (``info``, ``evolve`` and its
``--resume``, ``replay``, ``report``): exit status 2, one line naming the file, and the file
untouched."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from anc_cli.cli import app
from tests.test_evolve import GOLDEN, ROOT, evolve_args, one_error_line

BOT = ROOT / "traces" / "low" / "train" / "bot-101.h5"


@pytest.fixture(scope="module")
def made(short_trace, tmp_path_factory) -> dict[str, Path]:
    """One sound artefact of each kind."""
    from typer.testing import CliRunner

    folder, runner = tmp_path_factory.mktemp("sound"), CliRunner()
    files = {"trace": short_trace, "weights": GOLDEN / "wave.h5",
             "evolution": folder / "evolution.h5", "trajectory": folder / "trajectory.h5",
             "partners": folder / "partners.h5"}
    commands = [evolve_args(short_trace, files["evolution"], "--evaluations", "2",
                            "--workers", "1"),
                ["replay", "--trace", str(short_trace), "--baseline", "wave", "--quiet",
                 "--out", str(files["trajectory"])],
                ["replay", "--trace", str(short_trace), "--trace", str(BOT), "--baseline",
                 "wave", "--quiet", "--out", str(files["partners"])]]
    for command in commands:
        result = runner.invoke(app, command)
        assert result.exit_code == 0, result.output
    return files


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _future(path: Path) -> None:
    with h5py.File(path, "r+") as fh:
        fh.attrs["anc_schema"] = 99


FIRST_REQUIRED = {"evolution": "best", "trace": "actions/move", "weights": "train/loss",
                  "trajectory": "ball/position", "partners": "games/rise"}
FINITE = {"evolution": "best", "weights": None, "partners": "games/rise"}  # None: the first net
SHORTENED = {"evolution": "history/fitness", "trace": "actions/bend",
             "partners": "games/outcome"}  # a dataset that must match another's length


def _missing(kind: str):
    def damage(path: Path) -> None:
        with h5py.File(path, "r+") as fh:
            del fh[FIRST_REQUIRED[kind]]
    return damage


def _nan(kind: str):
    def damage(path: Path) -> None:
        with h5py.File(path, "r+") as fh:
            name = FINITE[kind] or next(n for n in _datasets(fh) if n.startswith("net"))
            values = fh[name][...].astype(float)
            values.flat[0] = np.nan
            del fh[name]
            fh[name] = values
    return damage


def _shortened(kind: str):
    def damage(path: Path) -> None:
        with h5py.File(path, "r+") as fh:
            values = fh[SHORTENED[kind]][...]
            del fh[SHORTENED[kind]]
            fh[SHORTENED[kind]] = values[:-1]
    return damage


def _datasets(fh) -> list[str]:
    names: list[str] = []
    fh.visititems(lambda name, item: names.append(name) if isinstance(item, h5py.Dataset)
                  else None)
    return names


def damages(kind: str) -> dict:
    found = {"truncated": _truncate, "future schema": _future, "missing": _missing(kind),
             "another kind": None}
    if kind in FINITE:
        found["NaN"] = _nan(kind)
    if kind in SHORTENED:
        found["shortened"] = _shortened(kind)
    return found


READERS = {  # kind -> the commands that read it: (name, arguments given the folder and file)
    "evolution": {
        "info": lambda d, f: ["info", str(f)],
        "evolve --resume": lambda d, f: evolve_args(d / "short.h5", f, "--evaluations", "4",
                                                    "--resume"),
        "replay": lambda d, f: ["replay", str(f)],
        "report": lambda d, f: ["report", str(d), "--out", str(d / "report")],
    },
    "trace": {
        "info": lambda d, f: ["info", str(f)],
        "evolve": lambda d, f: ["evolve", "--trace", str(f), "--weights-dir", str(GOLDEN),
                                "--evaluations", "2", "--out", str(d / "new.h5")],
        "replay": lambda d, f: ["replay", "--trace", str(f), "--baseline", "wave"],
    },
    "weights": {
        "info": lambda d, f: ["info", str(f)],
        "evolve": lambda d, f: ["evolve", "--trace", str(d / "short.h5"), "--weights-dir",
                                str(d), "--evaluations", "2", "--out", str(d / "new.h5")],
        "report": lambda d, f: ["report", str(d), "--out", str(d / "report")],
    },
    "trajectory": {
        "info": lambda d, f: ["info", str(f)],
        "report": lambda d, f: ["report", str(d), "--out", str(d / "report")],
    },
    "partners": {
        "info": lambda d, f: ["info", str(f)],
        "report": lambda d, f: ["report", str(d), "--out", str(d / "report")],
    },
}
KIND_BLIND = ("info", "report")  # they read every kind: another kind is no error there
CASES = [(kind, damage, reader) for kind, readers in READERS.items()
         for damage in damages(kind) for reader in readers
         if not (damage == "another kind" and reader in KIND_BLIND)]


@pytest.mark.parametrize(("kind", "damage", "reader"), CASES)
def test_a_damaged_artefact_is_one_line_and_left_as_it_was(runner, made, tmp_path, kind,
                                                           damage, reader):
    folder = tmp_path / "in"
    folder.mkdir()
    shutil.copy(made["trace"], folder / "short.h5")
    for net in ("timing", "wave", "position", "presence"):
        if kind == "weights":
            shutil.copy(GOLDEN / f"{net}.h5", folder / f"{net}.h5")
    target = folder / ("wave.h5" if kind == "weights" else f"{kind}.h5")
    if kind == "trace":
        target = folder / "short.h5"
    if damage == "another kind":
        other = made["trajectory"] if kind != "trajectory" else made["partners"]
        shutil.copy(other, target)
    else:
        if kind not in ("trace", "weights"):
            shutil.copy(made[kind], target)
        damages(kind)[damage](target)
    before = hashlib.sha256(target.read_bytes()).hexdigest()
    line = one_error_line(runner.invoke(app, READERS[kind][reader](folder, target)))
    assert str(target) in line
    assert hashlib.sha256(target.read_bytes()).hexdigest() == before
    assert not (folder / "new.h5").exists()


def test_replay_refuses_weights_that_changed_and_an_accepted_out_of_range(runner, made,
                                                                           tmp_path):
    weights = tmp_path / "weights"
    shutil.copytree(GOLDEN, weights)
    with h5py.File(weights / "timing.h5", "r+") as fh:  # the same net, another file
        fh.attrs["created_utc"] = "2000-01-01T00:00:00Z"
    line = one_error_line(runner.invoke(app, ["replay", str(made["evolution"]),
                                              "--weights-dir", str(weights)]))
    assert "timing.h5" in line and "differs from the weights" in line
    line = one_error_line(runner.invoke(app, ["replay", str(made["evolution"]),
                                              "--accepted", "99"]))
    assert str(made["evolution"]) in line and "not 99" in line
