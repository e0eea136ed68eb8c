"""Shared fixtures: small artefacts of every kind, and the CLI runner."""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from anc_cli.store.format import write_artefact
from anc_cli.store.trace import read_trace, write_trace

ROOT = Path(__file__).parent.parent

SAMPLE_DATASETS = {
    "weights": {"net/W0": np.eye(3), "net/b0": np.zeros(3), "train/loss": np.linspace(1, 0, 5)},
    "trace": {"actions/move": np.zeros(10, np.int8), "actions/bend": np.ones(10, np.int8)},
    "evolution": {
        "best": np.arange(192, dtype=float),
        "history/evaluation": np.array([0, 3, 7]),
        "history/fitness": np.array([0.0, 0.1, 0.2]),
    },
    "trajectory": {"ball/position": np.zeros((4, 2)), "ball/velocity": np.zeros((4, 2))},
}


def pytest_collection_modifyitems(config, items):
    """Long end-to-end tests run only with ANC_LONG=1 (``make test-long``)."""
    if os.environ.get("ANC_LONG") == "1":
        return
    skip = pytest.mark.skip(reason="long test: run with ANC_LONG=1 (make test-long)")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def make_artefact(tmp_path: Path):
    """Write a small valid artefact of a kind; returns its path."""

    def make(kind: str, name: str | None = None, **kwargs) -> Path:
        path = tmp_path / (name or f"{kind}.h5")
        options = {"config": {"n_joints": 16}, "seed": 7, "summary": {"figure": 1.5}}
        options.update(kwargs)
        return write_artefact(path, kind, SAMPLE_DATASETS[kind], **options)

    return make


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


@dataclasses.dataclass(frozen=True)
class Ran:
    """What a CLI run gave (the parts the tests read of typer's Result)."""

    exit_code: int
    output: str
    stdout: str


@contextlib.contextmanager
def locked(path: Path):
    """Hold an exclusive lock on ``path`` (made if missing) while the block runs."""
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def pretrained(tmp_path_factory, worker_id) -> tuple[Path, Ran]:
    """``anc pretrain all --seed 0 --json`` run once per test run: (folder, CLI result).
    Under xdist the first worker to ask makes it in the run's shared temporary folder and the
    others wait for it and read it (each worker's session would train the four nets again)."""
    from anc_cli.cli import app

    def pretrain(out: Path) -> Ran:
        result = CliRunner().invoke(app, ["pretrain", "all", "--seed", "0", "--out-dir",
                                          str(out), "--json", "--quiet"])
        return Ran(result.exit_code, result.output, result.stdout)

    if worker_id == "master":  # not under xdist
        out = tmp_path_factory.mktemp("pretrained")
        return out, pretrain(out)
    shared = tmp_path_factory.getbasetemp().parent  # this run's, above every worker's own
    out, record = shared / "pretrained", shared / "pretrained.json"
    with locked(shared / "pretrained.lock"):
        if not record.is_file():
            out.mkdir()
            record.write_text(json.dumps(dataclasses.asdict(pretrain(out))))
    return out, Ran(**json.loads(record.read_text()))


@pytest.fixture(scope="session")
def short_trace(tmp_path_factory) -> Path:
    """The shipped low trace cut to 3 s after the release: a quick game."""
    trace = read_trace(ROOT / "traces" / "low.h5")
    end = trace.release_tick + 180
    cut = dataclasses.replace(trace, move=trace.move[:end], bend=trace.bend[:end])
    return write_trace(tmp_path_factory.mktemp("traces") / "short.h5", cut, seed=1)
