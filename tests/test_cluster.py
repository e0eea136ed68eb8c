"""``anc evolve --scheduler``: games on a real Dask cluster (a scheduler and two worker
processes on 127.0.0.1) give the bits ``--workers 1`` gives, also with a worker killed
mid-run; a scheduler killed mid-run stops the run with one line, its checkpoint intact."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from anc_cli.cli import app
from anc_cli.evolve.cluster import CONNECT_TIMEOUT_S
from anc_cli.store.format import read_artefact
from tests.dask_cluster import Cluster
from tests.test_evolve import evolve_args, one_error_line, same_run
from tests.tls_certs import OPENSSL, Certificates, make_certificates

BUDGET = ["--evaluations", "16", "--seed", "2", "--children", "2"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    running = Cluster(tmp_path_factory.mktemp("dask"))
    yield running
    running.stop()


@pytest.fixture(scope="module")
def serial(runner_module, short_trace, tmp_path_factory) -> Path:
    """The serial run every cluster run must equal."""
    out = tmp_path_factory.mktemp("serial") / "serial.h5"
    result = runner_module.invoke(app, evolve_args(short_trace, out, *BUDGET, "--workers", "1"))
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def runner_module():
    from typer.testing import CliRunner

    return CliRunner()


def started(trace: Path, out: Path, scheduler: str, *extra: str) -> subprocess.Popen:
    """``anc evolve`` on the cluster, in its own process, checkpointing every generation."""
    command = [sys.executable, "-m", "anc_cli", *evolve_args(
        trace, out, *BUDGET, "--scheduler", scheduler, "--checkpoint-seconds", "0", *extra)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_evaluations(out: Path, count: int, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        try:
            if read_artefact(out).meta["evaluations"] >= count:
                return
        except Exception:  # not written yet, or being renamed into place
            pass
        time.sleep(0.05)
    raise AssertionError(f"the run never reached {count} evaluations")


def test_a_run_on_the_cluster_is_the_serial_run(runner, short_trace, serial, cluster,
                                                 tmp_path):
    for scheduler in (str(cluster.scheduler_file), cluster.address):
        out = tmp_path / "cluster.h5"
        result = runner.invoke(app, evolve_args(short_trace, out, *BUDGET,
                                                "--scheduler", scheduler))
        assert result.exit_code == 0, result.output
        summary = json.loads(result.stdout)
        assert summary["scheduler"] == scheduler and summary["warnings"] == []
        assert same_run(serial, out)


def test_two_partners_on_the_cluster_are_the_serial_run(runner, short_trace, cluster,
                                                        tmp_path):
    traces = ["--trace", str(Path(__file__).parent.parent / "traces" / "low" / "train" /
                             "bot-101.h5")]
    alone, there = tmp_path / "alone.h5", tmp_path / "there.h5"
    budget = ["--evaluations", "6", "--compare", "mean"]
    for out, where in ((alone, ["--workers", "1"]),
                       (there, ["--scheduler", str(cluster.scheduler_file)])):
        result = runner.invoke(app, evolve_args(short_trace, out, *traces, *budget, *where))
        assert result.exit_code == 0, result.output
    assert same_run(alone, there)


def test_a_worker_killed_mid_run_changes_nothing(short_trace, serial, cluster, tmp_path):
    out = tmp_path / "killed.h5"
    process = started(short_trace, out, str(cluster.scheduler_file))
    wait_for_evaluations(out, 4, process)
    victim = cluster.worker_pids()[0]
    subprocess.run(["kill", "-KILL", str(victim)], check=True)
    _, stderr = process.communicate(timeout=180)
    assert process.returncode == 0, stderr
    assert read_artefact(out).meta["evaluations"] == 16 and same_run(serial, out)
    assert victim not in cluster.worker_pids()  # it was killed (its nanny started another)


def test_a_lost_scheduler_stops_the_run_with_one_line_and_resume_finishes_it(
        runner, short_trace, serial, tmp_path):
    doomed = Cluster(tmp_path / "doomed")
    try:
        out = tmp_path / "lost.h5"
        process = started(short_trace, out, str(doomed.scheduler_file))
        wait_for_evaluations(out, 4, process)
        doomed.kill_scheduler()
        _, stderr = process.communicate(timeout=120)
    finally:
        doomed.stop()
    assert process.returncode == 1
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("anc: error: ") and "scheduler" in lines[0]
    checkpoint = read_artefact(out).meta
    assert not checkpoint["done"] and 4 <= checkpoint["evaluations"] < 16
    resumed = runner.invoke(app, evolve_args(short_trace, out, *BUDGET, "--workers", "1",
                                             "--resume"))
    assert resumed.exit_code == 0, resumed.output
    assert same_run(serial, out)


def test_no_scheduler_there_is_one_line_and_exit_1(runner, short_trace, tmp_path):
    out = tmp_path / "never.h5"
    result = runner.invoke(app, evolve_args(short_trace, out, *BUDGET,
                                            "--scheduler", "tcp://127.0.0.1:9"))
    assert "no Dask scheduler answers at tcp://127.0.0.1:9" in one_error_line(result, 1)
    assert not out.exists()
    missing = runner.invoke(app, evolve_args(short_trace, out, *BUDGET,
                                             "--scheduler", str(tmp_path / "none.json")))
    assert "none.json" in one_error_line(missing, 1)


# ---------------------------------------------------------------------------- TLS
needs_openssl = pytest.mark.skipif(OPENSSL is None, reason="no openssl command to make "
                                   "the test certificates")


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    certificates = make_certificates(tmp_path_factory.mktemp("certs"))
    running = Cluster(tmp_path_factory.mktemp("dask-tls"), workers=1,
                      tls=certificates.options())
    yield running, certificates
    running.stop()


@needs_openssl
def test_a_run_on_a_tls_cluster_is_the_serial_run(runner, short_trace, serial, tls_cluster,
                                                  tmp_path):
    cluster, certificates = tls_cluster
    assert cluster.address.startswith("tls://127.0.0.1:")
    for scheduler in (cluster.address, str(cluster.scheduler_file)):
        out = tmp_path / "tls.h5"
        result = runner.invoke(app, evolve_args(short_trace, out, *BUDGET, "--scheduler",
                                                scheduler, *certificates.options()))
        assert result.exit_code == 0, result.output
        assert same_run(serial, out)


@needs_openssl
def test_a_tls_cluster_without_good_certificates_is_one_line_at_once(
        runner, short_trace, tls_cluster, tmp_path):
    cluster, certificates = tls_cluster
    out = tmp_path / "refused.h5"
    began = time.monotonic()
    bare = one_error_line(runner.invoke(app, evolve_args(
        short_trace, out, *BUDGET, "--scheduler", cluster.address)))
    assert "is a TLS scheduler: give --tls-ca-file, --tls-cert and --tls-key" in bare
    stranger = make_certificates(tmp_path / "other", "stranger")
    refused = one_error_line(runner.invoke(app, evolve_args(
        short_trace, out, *BUDGET, "--scheduler", cluster.address, *stranger.options())))
    assert "TLS handshake" in refused and "fail" in refused
    mismatched = Certificates(certificates.ca, certificates.cert, stranger.key)
    unloaded = one_error_line(runner.invoke(app, evolve_args(
        short_trace, out, *BUDGET, "--scheduler", cluster.address, *mismatched.options())))
    assert "do not load" in unloaded
    partial = one_error_line(runner.invoke(app, evolve_args(
        short_trace, out, *BUDGET, "--scheduler", cluster.address,
        "--tls-cert", str(certificates.cert))))
    assert "--tls-ca-file is missing" in partial
    plain = one_error_line(runner.invoke(app, evolve_args(
        short_trace, out, *BUDGET, "--scheduler", "tcp://127.0.0.1:9", *certificates.options())))
    assert "for a tls:// scheduler" in plain
    assert time.monotonic() - began < CONNECT_TIMEOUT_S  # (each one at once, no timeout)
    assert not out.exists()


@needs_openssl
def test_dasks_own_tls_config_still_works(short_trace, serial, tls_cluster, tmp_path):
    cluster, certificates = tls_cluster
    out = tmp_path / "config.h5"
    env = dict(os.environ, DASK_DISTRIBUTED__COMM__TLS__CA_FILE=str(certificates.ca),
               DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT=str(certificates.cert),
               DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY=str(certificates.key))
    done = subprocess.run([sys.executable, "-m", "anc_cli", *evolve_args(
        short_trace, out, *BUDGET, "--scheduler", cluster.address)], env=env,
        capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert same_run(serial, out)
