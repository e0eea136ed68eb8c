"""Faults a user meets, command by command (README, "Faults"): a write that fails (injected at
each write, and a real full filesystem), the output's folder removed mid-run, SIGTERM, SIGKILL
then ``--resume``, and a second process on the same output. Each ends in one line, no
traceback and no signal, with nothing replaced, no temporary file left, and a long run's last
checkpoint kept."""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from anc_cli import atomic
from anc_cli.cli import app
from anc_cli.store.format import read_artefact
from tests.test_evolve import GOLDEN, ROOT, evolve_args, one_error_line, same_run
from tests.test_report import pipeline  # noqa: F401 (a fixture: the report's small folder)

LOW = str(ROOT / "traces" / "low.h5")
HELD_OUT = str(ROOT / "traces" / "low" / "held-out")
BUDGET = ["--evaluations", "16", "--seed", "3", "--workers", "1"]
OLD = b"the file as it was before\n"


def temporary_files(folder: Path) -> list[Path]:
    return sorted(folder.rglob(f"*{atomic.TEMP_SUFFIX}"))


def fail_write(monkeypatch, at: int, cause: int = errno.ENOSPC) -> list[Path]:
    """Make the ``at``-th atomic write of this process (0 first) fail with ``cause``, as a
    full disk fails it; returns the list the attempted writes are appended to."""
    attempted: list[Path] = []
    sync = atomic._fsync

    def failing(path: Path) -> None:
        attempted.append(path)
        if len(attempted) - 1 == at:
            raise OSError(cause, os.strerror(cause))
        sync(path)

    monkeypatch.setattr(atomic, "_fsync", failing)
    return attempted


def writes_of(monkeypatch, runner, args: list[str]) -> int:
    """How many atomic writes a command makes when nothing fails."""
    attempted = fail_write(monkeypatch, at=-1)
    assert runner.invoke(app, args).exit_code == 0
    monkeypatch.undo()
    return len(attempted)


def commands(folder: Path, report_folder: Path) -> dict[str, tuple[list[str], Path]]:
    """Each command -> (its arguments, the folder it writes into)."""
    out = folder / "out"
    return {
        "record": (["record", "--bot", "low", "--seconds", "2", "--out", str(out / "t.h5"),
                    "--quiet"], out),
        "replay": (["replay", "--baseline", "wave", "--trace", LOW, "--out", str(out / "r.h5"),
                    "--gif", str(out / "r.gif"), "--gif-fps", "2", "--quiet"], out),
        "replay-set": (["replay", "--baseline", "wave", "--trace", HELD_OUT, "--out",
                        str(out / "p.h5"), "--quiet"], out),
        "pretrain": (["pretrain", "timing", "--out-dir", str(out), "--quiet"], out),
        "report": (["report", str(report_folder), "--out", str(out), "--quiet"], out),
    }


def first_output(command: str, args: list[str], out: Path) -> Path:
    """The file a command writes first, made beforehand to see that nothing replaces it."""
    if command in ("report", "pretrain"):
        return out / ("report.md" if command == "report" else "timing.h5")
    return Path(args[args.index("--out") + 1])


@pytest.mark.parametrize("command", ["record", "replay", "replay-set", "pretrain", "report"])
def test_a_write_that_fails_is_one_line_exit_1_and_replaces_nothing(runner, monkeypatch,
                                                                    tmp_path, pipeline,  # noqa: F811
                                                                    command):
    args, out = commands(tmp_path, pipeline)[command]
    count = writes_of(monkeypatch, runner, args)
    assert count >= 1
    for at in sorted({0, count // 2, count - 1}):
        shutil.rmtree(out)
        out.mkdir()
        old = first_output(command, args, out)
        old.write_bytes(OLD)
        attempted = fail_write(monkeypatch, at)
        line = one_error_line(runner.invoke(app, args), 1)
        monkeypatch.undo()
        failed = attempted[at]
        target = failed.parent / failed.name[1:].rsplit(".", 2)[0]
        assert line == f"anc: error: {target}: cannot be written (No space left on device)"
        if target == old:  # (a file written before the one that failed is kept, finished)
            assert old.read_bytes() == OLD
        assert temporary_files(tmp_path) == []


def test_a_checkpoint_that_fails_keeps_the_last_and_resume_is_the_whole_run(
        runner, monkeypatch, short_trace, tmp_path):
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, evolve_args(short_trace, whole, *BUDGET)).exit_code == 0
    out = tmp_path / "run.h5"
    args = evolve_args(short_trace, out, *BUDGET, "--checkpoint-seconds", "0")
    fail_write(monkeypatch, at=0)
    first = one_error_line(runner.invoke(app, args), 1)
    assert first.endswith("cannot be written (No space left on device); no checkpoint of it "
                          "was written") and not out.exists()
    fail_write(monkeypatch, at=3)
    line = one_error_line(runner.invoke(app, args), 1)
    monkeypatch.undo()
    kept = read_artefact(out).meta
    assert f"its last checkpoint ({kept['evaluations']} mutants) is kept: --resume" in line
    assert not kept["done"] and temporary_files(tmp_path) == []
    resumed = runner.invoke(app, [*args, "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert same_run(whole, out)


# ------------------------------------------------------------ a real full filesystem
@pytest.fixture
def small_disk(tmp_path):
    """A tmpfs of a given size mounted in ``tmp_path`` (skipped where none can be mounted:
    not root, or no mount permission)."""
    mounted: list[Path] = []

    def mount(size: str) -> Path:
        where = tmp_path / f"disk-{len(mounted)}"
        where.mkdir()
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                               str(where)], capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.decode().strip()})")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], check=False)


def anc(*args: str, **options) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "anc_cli", *args], capture_output=True,
                          text=True, timeout=300, **options)


def failed_in_one_line(done: subprocess.CompletedProcess, target: Path | str) -> str:
    """Exit 1 (no signal), one or two lines on stderr, no traceback, naming ``target`` (or a
    file whose path begins so)."""
    assert done.returncode == 1, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert 1 <= len(lines) <= 2 and "Traceback" not in done.stderr
    assert lines[-1].startswith(f"anc: error: {target}")
    assert ": cannot be written (No space left on device)" in lines[-1]
    return lines[-1]


@pytest.mark.parametrize(("command", "size"), [("replay", "40k"), ("record", "8k")])
def test_a_full_small_disk_is_one_line_and_leaves_everything_as_it_was(small_disk, command,
                                                                       size):
    disk = small_disk(size)  # (a 20-s trace takes 11 kB: it fits in 40 kB)
    out = disk / "X.h5"
    out.write_bytes(OLD)
    args = {"replay": ["replay", "--baseline", "straight", "--trace", LOW],
            "record": ["record", "--bot", "low", "--seconds", "20"]}[command]
    failed_in_one_line(anc(*args, "--out", str(out), "--quiet"), out)
    assert out.read_bytes() == OLD and sorted(disk.iterdir()) == [out]


def test_an_evolution_whose_disk_fills_keeps_its_checkpoint_and_resumes_to_the_whole_run(
        runner, small_disk, short_trace, tmp_path):
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, evolve_args(short_trace, whole, *BUDGET)).exit_code == 0
    disk = small_disk("2m")
    out = disk / "run.h5"
    args = evolve_args(short_trace, out, *BUDGET, "--checkpoint-seconds", "0")
    process = subprocess.Popen([sys.executable, "-m", "anc_cli", *args],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: evaluations(out) >= 4, process)
    filler = disk / "filler"
    fill(filler)
    _, stderr = process.communicate(timeout=120)
    done = subprocess.CompletedProcess(args, process.returncode, "", stderr)
    assert "its last checkpoint (" in failed_in_one_line(done, out)
    assert 4 <= evaluations(out) < 16 and temporary_files(disk) == []
    filler.unlink()
    resumed = runner.invoke(app, [*args, "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert same_run(whole, out)


def test_a_sweep_on_a_full_disk_is_one_line(small_disk, short_trace):
    disk = small_disk("40k")
    done = anc("sweep", "--seeds", "0", "--trace", str(short_trace), "--weights-dir",
               str(GOLDEN), "--evaluations", "4", "--out-dir", str(disk / "sweep"), "--quiet")
    failed_in_one_line(done, f"{disk / 'sweep' / 'seed-0'}.")  # the run, or its replay
    assert temporary_files(disk) == []


def fill(path: Path) -> None:
    """Write ``path`` until its filesystem has no space left."""
    with open(path, "wb") as fh:
        try:
            while True:
                fh.write(b"\0" * 65536)
                fh.flush()
        except OSError as err:
            assert err.errno == errno.ENOSPC


def evaluations(out: Path) -> int:
    try:
        return read_artefact(out).meta["evaluations"]
    except Exception:  # not written yet
        return -1


def wait_for(ready, process: subprocess.Popen, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and process.poll() is None:
        if ready():
            return
        time.sleep(0.05)
    raise AssertionError(f"never ready (exit status {process.poll()})")


# ---------------------------------------------------- a folder removed, SIGTERM, SIGKILL
def started(trace: Path, out: Path) -> subprocess.Popen:
    args = evolve_args(trace, out, *BUDGET, "--checkpoint-seconds", "0")
    return subprocess.Popen([sys.executable, "-m", "anc_cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_a_runs_folder_removed_mid_run_is_made_again_and_the_run_ends_whole(
        runner, short_trace, tmp_path):
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, evolve_args(short_trace, whole, *BUDGET)).exit_code == 0
    out = tmp_path / "runs" / "run.h5"
    process = started(short_trace, out)
    wait_for(lambda: evaluations(out) >= 4, process)
    shutil.rmtree(out.parent)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 0, stderr
    assert same_run(whole, out)


def test_sigterm_stops_a_run_in_one_line_its_checkpoint_kept_and_resume_ends_it(
        runner, short_trace, tmp_path):
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, evolve_args(short_trace, whole, *BUDGET)).exit_code == 0
    out = tmp_path / "run.h5"
    process = started(short_trace, out)
    wait_for(lambda: evaluations(out) >= 4, process)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143 and stderr.strip() == "anc: error: terminated (SIGTERM)"
    assert evaluations(out) < 16 and temporary_files(tmp_path) == []
    assert not (tmp_path / ".run.h5.lock").exists()
    resumed = runner.invoke(app, [*evolve_args(short_trace, out, *BUDGET), "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert same_run(whole, out)


def test_sigterm_mid_pretraining_keeps_the_nets_it_finished(tmp_path):
    out = tmp_path / "nets"
    process = subprocess.Popen([sys.executable, "-m", "anc_cli", "pretrain", "all", "--out-dir",
                                str(out), "--quiet"], stderr=subprocess.PIPE, text=True)
    wait_for(lambda: (out / "timing.h5").exists(), process)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143 and stderr.strip() == "anc: error: terminated (SIGTERM)"
    assert read_artefact(out / "timing.h5").kind == "weights"  # finished before: kept whole
    assert temporary_files(tmp_path) == []


def test_a_second_writer_is_refused_and_a_killed_ones_lock_and_leftovers_block_nothing(
        runner, short_trace, tmp_path):
    out = tmp_path / "run.h5"
    process = started(short_trace, out)
    wait_for(lambda: evaluations(out) >= 2, process)
    second = anc(*evolve_args(short_trace, out, *BUDGET))
    assert second.returncode == 2, second.stderr
    assert second.stderr.strip() == (f"anc: error: {out}: in use by another anc process "
                                     f"(pid {process.pid}); wait for it to end, or give "
                                     f"another output")
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    leftover = tmp_path / ".run.h5.x1y2z3.tmp"  # as a write cut by SIGKILL leaves one
    leftover.write_bytes(b"half")
    resumed = runner.invoke(app, [*evolve_args(short_trace, out, *BUDGET), "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert read_artefact(out).meta["done"] and sorted(tmp_path.iterdir()) == [out]


@pytest.mark.parametrize("command", ["report", "sweep"])
def test_a_folder_in_use_by_another_process_is_refused_in_one_line(runner, short_trace,
                                                                   tmp_path, command):
    folder = tmp_path / "in-use"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from anc_cli.atomic import one_writer\n"
         f"with one_writer({str(folder)!r}, folder=True):\n"
         "    print('held', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        args = {"report": ["report", str(tmp_path), "--out", str(folder)],
                "sweep": ["sweep", "--seeds", "0", "--trace", str(short_trace),
                          "--weights-dir", str(GOLDEN), "--evaluations", "2", "--out-dir",
                          str(folder)]}[command]
        line = one_error_line(runner.invoke(app, args))
        assert line.startswith(f"anc: error: {folder}: in use by another anc process (pid "
                               f"{holder.pid})")
    finally:
        holder.kill()
        holder.wait()
    again = runner.invoke(app, args)  # the holder killed: its lock blocks nothing
    assert "in use" not in again.output
