"""``anc sweep``: each (setting, seed) is the run ``anc evolve --seed K`` makes, bit for bit,
on local processes or a Dask cluster; running it again resumes and skips; bad input is one
line and exit status 2."""

from __future__ import annotations

import dataclasses
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from anc_cli.cli import app
from anc_cli.stages.sweep import parse_grid, parse_seeds
from anc_cli.store.format import read_artefact
from anc_cli.store.trace import read_trace, write_trace
from tests.dask_cluster import Cluster
from tests.test_evolve import GOLDEN, ROOT, evolve_args, hears_ctrl_c, one_error_line, same_run

BUDGET = ["--evaluations", "8", "--children", "2"]


def sweep_args(trace: Path, out_dir: Path, seeds: str, *extra: str) -> list[str]:
    return ["sweep", "--seeds", seeds, "--out-dir", str(out_dir), "--draws", "1", "--json",
            "--quiet", "--trace", str(trace), "--weights-dir", str(GOLDEN), *BUDGET, *extra]


def test_help_lists_every_evolve_option_a_sweep_forwards(runner):
    """A sweep's own parser does not declare anc evolve's options: its help names each one it
    gives every run, and none of those it sets itself."""
    from typer.main import get_command

    from anc_cli.cli.sweeping import SWEEPS_OWN

    commands = get_command(app).commands
    forwarded = {flag for param in commands["evolve"].params for flag in param.opts
                 if flag.startswith("--") and flag not in SWEEPS_OWN and flag != "--help"}
    assert len(forwarded) > 30
    text = commands["sweep"].help
    listed = text[text.index("anc evolve's options"):]
    assert {flag for flag in forwarded if f"{flag}," not in listed and f"{flag}." not in listed
            and f"{flag};" not in listed} == set()
    assert not [flag for flag in SWEEPS_OWN if f" {flag}," in listed or f" {flag};" in listed]
    result = runner.invoke(app, ["sweep", "--help"])
    assert result.exit_code == 0 and "anc evolve's options" in result.output


@pytest.fixture(scope="module")
def serial_runs(short_trace, tmp_path_factory) -> dict[int, Path]:
    """``anc evolve --seed K --workers 1`` for seeds 0, 1 and 2."""
    from typer.testing import CliRunner

    folder, runs = tmp_path_factory.mktemp("serial"), {}
    for seed in range(3):
        runs[seed] = folder / f"seed-{seed}.h5"
        result = CliRunner().invoke(app, evolve_args(short_trace, runs[seed], *BUDGET,
                                                     "--seed", str(seed), "--workers", "1"))
        assert result.exit_code == 0, result.output
    return runs


def test_seeds_and_grids_parse_to_what_they_say():
    assert parse_seeds("0-3,7,2") == (0, 1, 2, 3, 7)
    assert parse_grid([]) == [()]
    cost, compare = ("effort-cost", 0.0), ("compare", "stored")
    assert parse_grid(["effort-cost=0,0.02", "compare=stored,mean"]) == [
        (cost, compare), (cost, ("compare", "mean")),
        (("effort-cost", 0.02), compare), (("effort-cost", 0.02), ("compare", "mean"))]
    assert parse_grid(["children=1,2", "touch-gene=true"])[1] == (("children", 2),
                                                                  ("touch-gene", True))


def test_a_sweep_is_its_seeds_runs_and_again_it_skips_them(runner, short_trace, serial_runs,
                                                           tmp_path):
    result = runner.invoke(app, sweep_args(short_trace, tmp_path, "0-2", "--workers", "2"))
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["runs"] == 3 and summary["finished_now"] == 3
    for seed, serial in serial_runs.items():
        assert same_run(serial, tmp_path / f"seed-{seed}.h5")
        replay = read_artefact(tmp_path / f"seed-{seed}.replay.h5")
        assert replay.kind == "trajectory" and replay.summary["fresh_draws"] == 1
    again = json.loads(runner.invoke(app, sweep_args(short_trace, tmp_path, "0-2")).stdout)
    assert again["finished_now"] == 0 and again["skipped"] == 3
    assert [r["status"] for r in again["results"]] == ["finished"] * 3
    (tmp_path / "seed-1.replay.h5").unlink()  # killed between its evolution and its replay
    third = json.loads(runner.invoke(app, sweep_args(short_trace, tmp_path, "0-2")).stdout)
    assert third["finished_now"] == 1 and (tmp_path / "seed-1.replay.h5").exists()
    assert same_run(serial_runs[1], tmp_path / "seed-1.h5")


def test_a_grid_gives_a_folder_per_setting_with_the_settings_runs(runner, short_trace,
                                                                  serial_runs, tmp_path):
    result = runner.invoke(app, sweep_args(short_trace, tmp_path, "1", "--workers", "2",
                                           "--grid", "effort-cost=0,0.02"))
    assert result.exit_code == 0, result.output
    assert same_run(serial_runs[1], tmp_path / "effort-cost=0.0" / "seed-1.h5")
    costly = read_artefact(tmp_path / "effort-cost=0.02" / "seed-1.h5")
    assert costly.config["evolve"]["effort_cost"] == 0.02


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups: POSIX")
@pytest.mark.parametrize(("stop", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["ctrl-c", "sigterm"])
def test_an_interrupted_sweep_resumes_to_the_same_runs(runner, short_trace, serial_runs,
                                                        tmp_path, stop, status):
    command = [sys.executable, "-m", "anc_cli", *sweep_args(
        short_trace, tmp_path, "0-1", "--workers", "2", "--checkpoint-seconds", "0")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True, preexec_fn=hears_ctrl_c)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not _under_way(tmp_path / "seed-0.h5"):
        time.sleep(0.05)
    process.send_signal(stop)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == status and len(stderr.strip().splitlines()) == 1, stderr
    assert not read_artefact(tmp_path / "seed-0.h5").meta["done"]
    assert not list(tmp_path.rglob("*.tmp")) and not list(tmp_path.rglob("*.lock"))
    result = runner.invoke(app, sweep_args(short_trace, tmp_path, "0-1", "--workers", "2"))
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"][0]["status"] == "unfinished"
    for seed in (0, 1):
        assert same_run(serial_runs[seed], tmp_path / f"seed-{seed}.h5")


def _under_way(path: Path) -> bool:
    try:
        return read_artefact(path).meta["evaluations"] >= 2
    except Exception:  # not written yet, or being renamed into place
        return False


def test_a_sweep_on_a_cluster_is_the_same_runs(runner, short_trace, serial_runs,
                                               tmp_path_factory):
    cluster = Cluster(tmp_path_factory.mktemp("dask"))
    try:
        out = tmp_path_factory.mktemp("on-cluster")
        result = runner.invoke(app, sweep_args(short_trace, out, "0-2", "--scheduler",
                                               str(cluster.scheduler_file)))
    finally:
        cluster.stop()
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["scheduler"] == str(cluster.scheduler_file)
    for seed, serial in serial_runs.items():
        assert same_run(serial, out / f"seed-{seed}.h5")
        summary = read_artefact(out / f"seed-{seed}.h5").summary
        assert summary["scheduler"] == str(cluster.scheduler_file)  # its games went there


def test_a_local_sweep_plays_each_run_in_one_process(runner, short_trace, tmp_path):
    result = runner.invoke(app, sweep_args(short_trace, tmp_path, "0", "--workers", "2"))
    assert result.exit_code == 0, result.output
    assert read_artefact(tmp_path / "seed-0.h5").summary["workers"] == 1


@pytest.mark.parametrize(("extra", "said"), [
    (["--grid", "bogus=1,2"], "no evolve setting is called 'bogus'"),
    (["--grid", "children=two"], "children=two is not a whole number"),
    (["--seed", "3"], "--seed is the sweep's to set"),
    (["--compare", "median"], "compare"),
])
def test_bad_sweep_options_are_one_line(runner, short_trace, tmp_path, extra, said):
    line = one_error_line(runner.invoke(app, sweep_args(short_trace, tmp_path, "0", *extra)))
    assert said in line and "anc sweep" in line
    assert not any(tmp_path.iterdir())


def test_backward_seeds_are_one_line(runner, short_trace, tmp_path):
    line = one_error_line(runner.invoke(app, sweep_args(short_trace, tmp_path, "5-2")))
    assert "runs backwards" in line


# ------------------------------------------------------------------ statistics over seeds
def test_a12_and_the_medians_description():
    from anc_cli.report.sweep import a12, describe

    assert a12(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0])) == 0.5
    assert a12(np.array([4.0, 5.0]), np.array([1.0, 2.0])) == 1.0
    assert a12(np.array([1.0, 3.0]), np.array([2.0])) == 0.5
    values = np.array([0.1, 0.4, 0.2, 0.9, 0.3])
    described = describe(values)
    assert described["median"] == 0.3 and described["iqr"] == [0.2, 0.4]
    low, high = described["ci95"]
    assert 0.1 <= low <= 0.3 <= high <= 0.9 and describe(values) == described  # its own stream
    assert describe(np.array([]))["median"] is None and describe(values[:2])["ci95"] is None


@pytest.fixture(scope="module")
def experiments_sweep(short_trace, tmp_path_factory) -> Path:
    """Three seeds of each experiment, on the shipped traces cut to 3 s after the release
    (named high.h5 and low.h5: the experiments' names)."""
    from typer.testing import CliRunner

    traces, folder = tmp_path_factory.mktemp("cut"), tmp_path_factory.mktemp("sweep")
    for name in ("low", "high"):
        trace = read_trace(ROOT / "traces" / f"{name}.h5")
        end = trace.release_tick + 180
        cut = dataclasses.replace(trace, move=trace.move[:end], bend=trace.bend[:end])
        path = write_trace(traces / f"{name}.h5", cut, seed=1)
        result = CliRunner().invoke(app, [
            "sweep", "--seeds", "0-2", "--out-dir", str(folder / name), "--draws", "2",
            "--quiet", "--trace", str(path), "--weights-dir", str(GOLDEN),
            "--evaluations", "4", "--workers", "2"])
        assert result.exit_code == 0, result.output
    return folder


def test_the_report_of_a_sweep_tests_the_findings_across_seeds(runner, experiments_sweep,
                                                               tmp_path):
    from scipy import stats

    result = runner.invoke(app, ["report", str(experiments_sweep), "--out", str(tmp_path),
                                 "--json"])
    assert result.exit_code == 0, result.output
    sweep = json.loads(result.stdout)["sweep"]
    assert set(sweep["groups"]) == {"low", "high"}
    for group in sweep["groups"].values():
        assert group["seeds"] == [0, 1, 2]
        assert {"median", "iqr", "ci95", "n"} <= set(group["best_fitness"])
    waves = {name: [_replay_figures(experiments_sweep / name / f"seed-{k}.replay.h5")
                    ["wave_activity"] for k in range(3)] for name in ("high", "low")}
    shares = [_replay_figures(experiments_sweep / "low" / f"seed-{k}.replay.h5")["wave_share"]
              for k in range(3)]
    assert sweep["groups"]["low"]["state3_share"]["median"] == np.median(shares)
    assert sweep["groups"]["high"]["wave_activity"]["median"] == np.median(waves["high"])
    wave = next(v for v in sweep["verdicts"] if "less wave" in v["claim"])
    assert wave["groups"] == ["high", "low"] and wave["seeds"] == 3
    assert wave["p_value"] == stats.mannwhitneyu(waves["high"], waves["low"],
                                                 alternative="less").pvalue
    assert 0.0 <= wave["a12"] <= 1.0 and wave["holds"] == (wave["p_value"] < 0.05)
    assert {"report.md", "index.html", "sweep-measures.png"} <= {p.name for p in
                                                                 tmp_path.iterdir()}
    assert "Mann-Whitney U" in (tmp_path / "report.md").read_text()
    assert "Settings compared" not in (tmp_path / "index.html").read_text()  # no pair of one trace


def _replay_figures(path: Path) -> dict:
    """A replay's behaviour figures, from its ticks (as the pipeline's report reads them)."""
    from anc_cli.stages.analysis import behaviour_figures

    replay = read_artefact(path)
    return behaviour_figures(replay.datasets, replay.summary.get("release_tick") or 0)


def test_a_sweep_under_way_is_reported_without_its_unfinished_runs(runner, experiments_sweep,
                                                                  tmp_path):
    under_way = tmp_path / "under-way"
    shutil.copytree(experiments_sweep, under_way)
    (under_way / "low" / "seed-1.replay.h5").unlink()  # evolved, its replay not made yet
    result = runner.invoke(app, ["report", str(under_way), "--out", str(tmp_path / "out"),
                                 "--json"])
    assert result.exit_code == 0, result.output
    low = json.loads(result.stdout)["sweep"]["groups"]["low"]
    assert low["seeds"] == [0, 2] and low["unfinished"] == 1 and low["best_fitness"]["n"] == 2
    assert "1 runs still under way" in (tmp_path / "out" / "report.md").read_text()


def test_settings_side_by_side_are_compared_measure_by_measure(runner, short_trace,
                                                               tmp_path):
    base = ["--draws", "1", "--quiet", "--trace", str(short_trace), "--weights-dir",
            str(GOLDEN), "--evaluations", "6", "--workers", "2", "--seeds", "0-2"]
    for name, extra in (("hill", []), ("cma", ["--strategy", "cma", "--population", "3"])):
        result = runner.invoke(app, ["sweep", *base, "--out-dir", str(tmp_path / name), *extra])
        assert result.exit_code == 0, result.output
    report = runner.invoke(app, ["report", str(tmp_path), "--out", str(tmp_path / "r"),
                                 "--json"])
    assert report.exit_code == 0, report.output
    sweep = json.loads(report.stdout)["sweep"]
    assert sweep["groups"]["cma"]["strategy"] == "cma" and sweep["verdicts"] == []
    fitness = next(c for c in sweep["comparisons"] if c["measure"] == "best_fitness")
    assert sorted(fitness["groups"]) == ["cma", "hill"] and 0.0 <= fitness["p_value"] <= 1.0
    for page in ("report.md", "index.html"):
        text = (tmp_path / "r" / page).read_text()
        assert "Settings compared" in text and "No pair of experiments" in text


def test_a_run_of_another_experiment_in_the_folder_is_one_line(runner, short_trace, tmp_path):
    """A bad artefact found in a run's own process reaches the sweep whole: one line, exit 2."""
    from anc_cli.store.format import write_artefact

    stranger = tmp_path / "seed-0.h5"
    result = runner.invoke(app, evolve_args(short_trace, stranger, "--evaluations", "2",
                                            "--seed", "5", "--workers", "1"))
    assert result.exit_code == 0, result.output
    artefact = read_artefact(stranger)
    write_artefact(stranger, "evolution", artefact.datasets, config=artefact.config,
                   seed=artefact.seed, inputs=artefact.inputs,
                   meta=dict(artefact.meta, done=False), summary=artefact.summary)
    line = one_error_line(runner.invoke(app, sweep_args(short_trace, tmp_path, "0",
                                                        "--workers", "2")))
    assert "seed-0.h5" in line and "--seed 5" in line


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal: Linux")
def test_a_sweep_killed_with_sigkill_leaves_no_run_process_behind(short_trace, tmp_path):
    from tests.test_evolve import _alive, _children

    command = [sys.executable, "-m", "anc_cli", "sweep", "--seeds", "0-3", "--out-dir",
               str(tmp_path), "--quiet", "--trace", str(short_trace), "--weights-dir",
               str(GOLDEN), "--evaluations", "400", "--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, runs = time.monotonic() + 60, set()
    while time.monotonic() < deadline and len(runs) < 2:
        runs = {pid for pid in _children(process.pid) if _alive(pid)}
        time.sleep(0.05)
    assert len(runs) == 2, "the sweep should have started two run processes"
    process.kill()
    process.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(_alive(pid) for pid in runs):
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in runs)


@pytest.fixture(scope="module")
def partner_sweep(tmp_path_factory) -> Path:
    """Two seeds of each experiment evolved against a set of partners (``sets/<t>/train``:
    the shipped trace and a bot, cut to 3 s after the release), each best played against
    ``sets/<t>/held-out`` (two more bots)."""
    from typer.testing import CliRunner

    from anc_cli.config import WorldConfig
    from anc_cli.sim.bots import record_bot
    from tests.test_partners import cut

    root = tmp_path_factory.mktemp("partner-sweep")
    sets, folder = root / "sets", root / "sweep"
    for name, first in (("low", 101), ("high", 201)):
        (sets / name / "train").mkdir(parents=True)
        (sets / name / "held-out").mkdir()
        shipped = read_trace(ROOT / "traces" / f"{name}.h5")
        write_trace(sets / name / "train" / "shipped.h5", cut(shipped), seed=1)
        for k, where in ((0, "train"), (1, "held-out"), (2, "held-out")):
            bot, _ = record_bot(name, WorldConfig(), first + k, 12,
                                spread="busy" if name == "high" else "wide")
            write_trace(sets / name / where / f"bot-{first + k}.h5", cut(bot), seed=first + k)
        result = CliRunner().invoke(app, partner_sweep_args(sets, folder, name))
        assert result.exit_code == 0, result.output
    return folder


def partner_sweep_args(sets: Path, folder: Path, name: str, *extra: str) -> list[str]:
    """``anc sweep`` of seeds 0-1 of experiment ``name`` against ``sets/<name>/train``, each
    best played against ``sets/<name>/held-out``, into ``folder/partners/<name>``."""
    return ["sweep", "--seeds", "0-1", "--out-dir", str(folder / "partners" / name),
            "--draws", "1", "--quiet", "--trace", str(sets / name / "train"),
            "--held-out", str(sets / name / "held-out"), "--weights-dir", str(GOLDEN),
            "--evaluations", "2", "--touch-gene", "--workers", "2", *extra]


def test_a_partner_sweep_plays_the_held_out_set_on_fresh_draws_too(runner, partner_sweep,
                                                                   tmp_path):
    """The held-out partners are played on the run's noise and 2 fresh draws (the bar's); a
    sweep asked for more draws plays them again, one asked for fewer skips its runs."""
    from anc_cli.stages.partners import play_set

    held = read_artefact(partner_sweep / "partners" / "low" / "seed-1.held-out.h5")
    assert held.summary["fresh_draws"] == 2 and held.summary["traces"] == 2
    sets = partner_sweep.parent / "sets"
    direct = play_set(sorted((sets / "low" / "held-out").glob("*.h5")),
                      partner_sweep / "partners" / "low" / "seed-1.h5", draws=2)
    assert (held.summary["wins"], held.summary["fresh_wins"]) == (direct["wins"],
                                                                  direct["fresh_wins"])
    folder = tmp_path / "sweep"
    shutil.copytree(partner_sweep / "partners" / "low", folder / "partners" / "low")
    more = runner.invoke(app, [*partner_sweep_args(sets, folder, "low", "--held-out-draws",
                                                   "3"), "--json"])
    assert more.exit_code == 0, more.output
    assert json.loads(more.stdout)["finished_now"] == 2
    again = read_artefact(folder / "partners" / "low" / "seed-1.held-out.h5")
    assert again.summary["fresh_draws"] == 3 and again.summary["wins"] == held.summary["wins"]
    assert np.array_equal(again["games/rise"], held["games/rise"])
    fewer = runner.invoke(app, [*partner_sweep_args(sets, folder, "low", "--held-out-draws",
                                                    "1"), "--json"])
    assert json.loads(fewer.stdout)["skipped"] == 2


def test_partner_sweeps_are_judged_on_the_partners_they_never_met(runner, partner_sweep,
                                                                  tmp_path):
    """Runs evolved against a set are named by the set and paired by experiment; experiment 1
    is judged on the held-out partners' wave, and each robot by the 80 % bar."""
    from scipy import stats

    result = runner.invoke(app, ["report", str(partner_sweep), "--out", str(tmp_path),
                                 "--json"])
    assert result.exit_code == 0, result.output
    sweep = json.loads(result.stdout)["sweep"]
    assert {g: d["trace"] for g, d in sweep["groups"].items()} == {
        "partners/high": "high/train", "partners/low": "low/train"}
    games = {name: [read_artefact(partner_sweep / "partners" / name / f"seed-{k}.held-out.h5")
                    for k in range(2)] for name in ("high", "low")}
    waves = {name: [float(np.mean(a["games/wave_activity"])) for a in found]
             for name, found in games.items()}
    for name in ("high", "low"):
        described = sweep["groups"][f"partners/{name}"]["held_out_wave_activity"]
        assert described["n"] == 2 and described["median"] == np.median(waves[name])
    claims = {v["claim"]: v for v in sweep["verdicts"]}
    wave = next(v for c, v in claims.items() if "held-out partners" in c and "wave" in c)
    assert wave["groups"] == ["partners/high", "partners/low"] and wave["seeds"] == 2
    assert wave["p_value"] == stats.mannwhitneyu(waves["high"], waves["low"],
                                                 alternative="less").pvalue
    assert not any("state 3" in c for c in claims)  # the replay plays one partner only
    for name in ("high", "low"):
        bar = next(v for c, v in claims.items() if c.startswith(f"{name.capitalize()}-activity"))
        met = [a.summary["win_rate"] >= 0.8 and a.summary["fresh_win_rate"] >= 0.8
               for a in games[name]]
        assert bar["seeds"] == 2 and bar["share_holding"] == np.mean(met)
        assert bar["p_value"] == stats.binomtest(sum(met), 2, 0.5, alternative="greater").pvalue
    assert "wave activity on the held-out partners" in (tmp_path / "report.md").read_text()


def test_the_strip_plots_colour_each_experiment_whether_trace_or_set():
    from anc_cli.report.sweep import Group
    from anc_cli.report.sweep_document import colour

    assert [colour(Group(n, t, {})) for n, t in (("a", "high"), ("b", "high/train"),
                                                  ("c", "low"), ("d", "low/train"))] == [
        "tab:red", "tab:red", "tab:blue", "tab:blue"]


def test_a_set_and_a_trace_of_one_experiment_are_not_paired():
    from anc_cli.report.sweep import Group, _pairs

    single = [Group("a/high", "high", {}), Group("a/low", "low", {})]
    sets = [Group("a/high-set", "high/train", {}), Group("a/low-set", "low/train", {})]
    assert [(h.name, lo.name) for h, lo in _pairs(single + sets)] == [
        ("a/high", "a/low"), ("a/high-set", "a/low-set")]
