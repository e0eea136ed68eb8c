"""Artefacts written by earlier releases (anndata's habit): every kind reads, and the evolution
runs replay each accepted chromosome to its stored fitness.

Since 0.3 every product sums in a fixed order on any CPU (:mod:`anc_cli.numerics`); 0.1.0's
runs were computed with OpenBLAS's CPU-chosen kernels, so they replay to their stored numbers
within :data:`ROUNDING` (the same games, each step's last bits aside), not to the bit: the
goldens (``tests/golden``, made with 0.3's numerics) are held to the bit.

``tests/data/archives/<release>/`` holds one artefact of every kind made by that release (see
its README for the commands). Never rewrite them: add a folder for each release that changes a
schema, and keep the old ones.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from anc_cli.cli import app
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import read_artefact
from anc_cli.store.trace import read_trace
from anc_cli.store.weights import read_weights

ARCHIVES = Path(__file__).parent / "data" / "archives"
RELEASES = sorted(p for p in ARCHIVES.iterdir() if p.is_dir())
ROUNDING = 1e-12  # 0.1.0's BLAS sums against 0.3's ordered ones: measured 1.4e-14 at most
SIZES = {"timing": [19, 24, 16], "wave": [16, 9, 16], "position": [48, 24, 16],
         "presence": [48, 8, 1]}


def test_every_release_archives_every_kind():
    assert RELEASES, "no archived release under tests/data/archives"
    for release in RELEASES:
        kinds = {read_artefact(path).kind for path in release.glob("*.h5")}
        assert kinds == {"weights", "trace", "evolution", "trajectory"}, release


@pytest.mark.parametrize("release", RELEASES, ids=lambda p: p.name)
def test_archived_weights_and_trace_read(release):
    for name, sizes in SIZES.items():
        net, artefact = read_weights(release / f"{name}.h5", name)
        assert net.sizes == sizes and artefact.summary["bars_met"]
    trace = read_trace(release / "trace.h5")
    assert trace.ticks > trace.release_tick > 0 and trace.producer == "bot:low"


def _replayed_fitness(runner, release: Path, run: Path, accepted: int) -> float:
    result = runner.invoke(app, ["replay", str(run), "--trace", str(release / "trace.h5"),
                                 "--weights-dir", str(release), "--accepted", str(accepted),
                                 "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["stored_fitness"] is not None  # replayed on the run's own trace
    return summary["fitness"]


@pytest.mark.parametrize("release", RELEASES, ids=lambda p: p.name)
@pytest.mark.parametrize("genes", [192, 193])
def test_archived_runs_replay_to_their_stored_fitness(runner, release, genes):
    run = release / f"evolution-{genes}.h5"
    record = read_evolution(run)
    assert record.state.parent.shape == (genes,) and record.layout.size == genes
    history = record.state.history_fitness
    for accepted, stored in enumerate(history):
        replayed = _replayed_fitness(runner, release, run, accepted)
        assert replayed == pytest.approx(stored, rel=0, abs=ROUNDING)


@pytest.mark.parametrize("release", RELEASES, ids=lambda p: p.name)
def test_the_archived_trajectory_is_replayed_to_its_rounding(runner, release, tmp_path):
    archived = read_artefact(release / "trajectory.h5", "trajectory")
    source = next(ref for ref in archived.inputs if ref.kind == "evolution")
    run = release / Path(source.path).name
    out = tmp_path / "again.h5"
    result = runner.invoke(app, ["replay", str(run), "--trace", str(release / "trace.h5"),
                                 "--weights-dir", str(release), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    again = read_artefact(out, "trajectory")
    assert sorted(again.datasets) == sorted(archived.datasets)
    differing = [k for k, v in archived.datasets.items()
                 if not (np.array_equal(v, again[k]) if v.dtype.kind not in "fc"
                         else np.allclose(v, again[k], rtol=0, atol=ROUNDING))]
    assert differing == []
    assert again.summary["fitness"] == pytest.approx(archived.summary["fitness"], abs=ROUNDING)
