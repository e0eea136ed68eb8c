"""Replay through the CLI: record --bot, replay --baseline, info, and bit-identical reruns."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from anc_cli.cli import app
from anc_cli.store.format import read_artefact

TRACES = Path(__file__).resolve().parents[1] / "traces"


def _json(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_record_bot_then_replay_baseline_then_info(runner, tmp_path):
    trace = tmp_path / "low.h5"
    made = _json(runner.invoke(app, ["record", "--bot", "low", "--seed", "3", "--seconds", "20",
                                     "--out", str(trace), "--json"]))
    assert made["producer"] == "bot:low" and made["ticks"] == 1200
    out = tmp_path / "replay.h5"
    summary = _json(runner.invoke(app, ["replay", "--trace", str(trace), "--baseline", "wave",
                                        "--out", str(out), "--json"]))
    assert summary["won"] is True
    for key in ("won", "ticks", "rise_m", "max_height_m"):
        assert key in summary
    trajectory = read_artefact(out, "trajectory")
    assert trajectory["ball/position"].shape == (summary["ticks"], 2)
    assert trajectory["robot/sensors"].shape == (summary["ticks"], 48)
    assert trajectory.inputs[0].kind == "trace"
    for path, kind in ((trace, "trace"), (out, "trajectory")):
        info = _json(runner.invoke(app, ["info", str(path), "--json"]))
        assert info["kind"] == kind and info["summary"]


def test_replay_without_out_only_reports(runner):
    summary = _json(runner.invoke(app, ["replay", "--trace", str(TRACES / "high.h5"),
                                        "--json"]))
    assert summary["won"] is True and summary["controller"] == "straight"


@pytest.mark.parametrize("args, fragment", [
    (["replay", "--trace", "TRACE", "--baseline", "moonwalk"], "--baseline must be one of"),
    (["record", "--bot", "medium", "--out", "OUT"], "--bot must be one of"),
    (["replay", "--trace", "WEIGHTS"], "expected a 'trace' artefact"),
    (["record", "--bot", "low", "--seconds", "100000000", "--out", "OUT"], "--seconds"),
])
def test_bad_options_and_inputs_exit_2(runner, make_artefact, tmp_path, args, fragment):
    names = {"TRACE": str(TRACES / "low.h5"), "OUT": str(tmp_path / "x.h5"),
             "WEIGHTS": str(make_artefact("weights"))}
    result = runner.invoke(app, [names.get(a, a) for a in args])
    assert result.exit_code == 2
    assert fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.h5").exists()


def test_replays_in_two_fresh_processes_are_bit_identical(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}.h5"
        subprocess.run([sys.executable, "-m", "anc_cli", "replay", "--trace",
                        str(TRACES / "low.h5"), "--baseline", "wave", "--out", str(out),
                        "--quiet"], check=True)
        outs.append(read_artefact(out))
    first, second = outs
    assert set(first.datasets) == set(second.datasets)
    for name, array in first.datasets.items():
        assert array.tobytes() == second[name].tobytes(), name
    assert first.summary == second.summary
