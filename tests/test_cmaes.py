"""``anc evolve --strategy cma``: CMA-ES through the climber's evaluators and artefact. Its
samples come from the run's indexed streams, never global ``np.random``; one worker or two,
killed with SIGKILL and resumed, it ends with the same ``best`` and history, bit for bit."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from anc_cli.cli import app
from anc_cli.evolve.cmaes import default_population
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import read_artefact
from tests.test_evolve import evolve_args, one_error_line, same_run

CMA = ["--strategy", "cma", "--population", "6", "--sigma0", "0.2", "--seed", "3"]


@pytest.fixture(scope="module")
def serial_cma(short_trace, tmp_path_factory):
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("cma") / "serial.h5"
    state = np.random.get_state()
    result = CliRunner().invoke(app, evolve_args(short_trace, out, *CMA, "--evaluations", "24",
                                                 "--workers", "1"))
    assert result.exit_code == 0, result.output
    drawn_globally = not all(np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
                             for a, b in zip(state, np.random.get_state(), strict=True))
    return out, json.loads(result.stdout), drawn_globally


def test_cma_runs_in_whole_generations_from_its_own_streams(serial_cma):
    out, summary, drawn_globally = serial_cma
    assert not drawn_globally  # global np.random untouched
    record = read_evolution(out)
    assert summary["strategy"] == "cma" and record.evolve.strategy == "cma"
    assert record.state.evaluations == 24 and len(record.state.scores) == 24  # 4 generations
    every = [record.state.history_score[0], *record.state.scores]  # evaluation 0 on
    assert record.state.parent_score == max(every)  # the best so far: a sample, or the initial
    assert every[record.state.parent_index] == record.state.parent_score
    assert len(set(np.round(record.state.scores, 12))) > 1  # the samples differ
    assert default_population(193) == 19 and default_population(192) == 19


def test_cma_on_two_workers_is_the_serial_run(runner, short_trace, serial_cma, tmp_path):
    out = tmp_path / "two.h5"
    result = runner.invoke(app, evolve_args(short_trace, out, *CMA, "--evaluations", "24",
                                            "--workers", "2"))
    assert result.exit_code == 0, result.output
    assert same_run(serial_cma[0], out)


def test_cma_killed_and_resumed_is_the_uninterrupted_run(runner, short_trace, serial_cma,
                                                         tmp_path):
    out = tmp_path / "killed.h5"
    command = [sys.executable, "-m", "anc_cli", *evolve_args(
        short_trace, out, *CMA, "--evaluations", "24", "--workers", "1",
        "--checkpoint-seconds", "0")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if read_artefact(out).meta["evaluations"] >= 12:
                break
        except Exception:  # not written yet, or being renamed into place
            pass
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    partial = read_artefact(out).meta
    assert not partial["done"] and 12 <= partial["evaluations"] < 24
    resumed = runner.invoke(app, evolve_args(short_trace, out, *CMA, "--evaluations", "24",
                                             "--workers", "2", "--resume"))
    assert resumed.exit_code == 0, resumed.output
    assert same_run(serial_cma[0], out)


def test_a_cma_run_replays_its_best_and_refuses_accepted(runner, serial_cma):
    out = serial_cma[0]
    replayed = runner.invoke(app, ["replay", str(out), "--json"])
    assert replayed.exit_code == 0, replayed.output
    summary = json.loads(replayed.stdout)
    assert summary["fitness"] == summary["stored_fitness"]
    line = one_error_line(runner.invoke(app, ["replay", str(out), "--accepted", "1"]))
    assert "cma run" in line and "--accepted" in line


@pytest.mark.parametrize(("extra", "said"), [
    (["--strategy", "cma", "--compare", "mean"], "neither --compare mean nor --children"),
    (["--strategy", "cma", "--children", "4"], "neither --compare mean nor --children"),
    (["--strategy", "cma", "--population", "1"], "population must be 0"),
    (["--strategy", "cma", "--sigma0", "0"], "sigma0 must be positive"),
    (["--strategy", "annealing"], "strategy must be one of"),
])
def test_impossible_cma_options_are_one_line(runner, short_trace, tmp_path, extra, said):
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "e.h5",
                                                         "--evaluations", "4", *extra)))
    assert said in line
    assert not (tmp_path / "e.h5").exists()


def test_a_damaged_cma_history_cannot_be_resumed(runner, short_trace, serial_cma, tmp_path):
    from anc_cli.store.format import write_artefact

    artefact = read_artefact(serial_cma[0])
    broken = tmp_path / "broken.h5"
    data = dict(artefact.datasets)
    data["history/all_scores"] = data["history/all_scores"][:-1]
    write_artefact(broken, "evolution", data, config=artefact.config, seed=artefact.seed,
                   inputs=artefact.inputs, meta=dict(artefact.meta, done=False),
                   summary=artefact.summary)
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, broken, *CMA,
                                                         "--evaluations", "30", "--resume")))
    assert "broken.h5" in line and "cannot be resumed" in line
