"""Replay determinism: the golden trajectory is reproduced bit for bit, and two replays of the
same artefact and trace are identical."""

from __future__ import annotations

import numpy as np

from anc_cli.cli import app
from anc_cli.store.format import read_artefact
from tests.golden_trajectory import GOLDEN, record

GOLDEN_DATASETS = 25  # world (11) + controller (8) + activity per module (6)


def test_golden_trajectory_is_reproduced_exactly(tmp_path):
    golden = read_artefact(GOLDEN / "trajectory.h5").datasets
    recorder, result, _ = record(tmp_path)
    fresh = recorder.arrays()
    assert sorted(fresh) == sorted(golden) and len(golden) == GOLDEN_DATASETS
    differing = [name for name in golden if not np.array_equal(fresh[name], golden[name])]
    assert differing == [], f"drifted from tests/golden/trajectory.h5 (make golden): {differing}"
    assert result.ticks == 240 and result.release_tick == 152


def test_two_replays_of_one_artefact_are_identical(runner, short_trace, tmp_path):
    run = tmp_path / "run.h5"
    assert runner.invoke(app, ["evolve", "--trace", str(short_trace), "--weights-dir",
                               str(GOLDEN), "--evaluations", "3", "--workers", "1", "--out",
                               str(run), "--quiet"]).exit_code == 0
    replays = []
    for name in ("a.h5", "b.h5"):
        result = runner.invoke(app, ["replay", str(run), "--out", str(tmp_path / name), "-q"])
        assert result.exit_code == 0, result.output
        replays.append(read_artefact(tmp_path / name))
    first, second = replays
    assert sorted(first.datasets) == sorted(second.datasets)
    assert all(np.array_equal(first.datasets[k], second.datasets[k]) for k in first.datasets)
    assert first.summary == second.summary and first.config == second.config
