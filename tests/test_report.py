"""``anc report``: figures, report.md and index.html from a folder of small artefacts."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from PIL import Image

from anc_cli.brain.controller import NETS
from anc_cli.cli import app
from anc_cli.config import ControllerConfig
from anc_cli.report.collect import collect
from anc_cli.report.figures import FIGURES, height_replays
from anc_cli.store.evolution import read_evolution

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def pipeline(short_trace, tmp_path_factory) -> Path:
    """A small pipeline folder: the golden nets, a 4-mutant run on a short trace named
    ``low``, its replay and both baselines' replays."""
    from typer.testing import CliRunner

    runner = CliRunner()
    folder = tmp_path_factory.mktemp("pipeline")
    for net in NETS:
        shutil.copy(GOLDEN / f"{net}.h5", folder / f"{net}.h5")
    inputs = tmp_path_factory.mktemp("pipeline-inputs")  # (a module may make its own pipeline)
    trace = shutil.copy(short_trace, inputs / "low.h5")
    held_out = inputs / "sets" / "low" / "held-out"
    held_out.mkdir(parents=True)
    shutil.copy(short_trace, held_out / "a.h5")
    shutil.copy(ROOT / "traces" / "low" / "held-out" / "bot-152.h5", held_out / "b.h5")
    commands = [
        ["evolve", "--trace", str(trace), "--weights-dir", str(folder), "--evaluations", "4",
         "--workers", "1", "--out", str(folder / "evolved-low.h5"), "--quiet"],
        ["replay", str(folder / "evolved-low.h5"), "--out", str(folder / "replay-low.h5"),
         "--gif", str(folder / "replay-low.gif"), "--gif-fps", "5", "--draws", "2", "--quiet"],
        ["replay", str(folder / "evolved-low.h5"), "--no-ball", "--out",
         str(folder / "replay-low-noball.h5"), "--quiet"],
        *[["replay", "--baseline", b, "--trace", str(trace), "--out",
           str(folder / f"replay-low-{b}.h5"), "--quiet"] for b in ("straight", "wave")],
        ["replay", str(folder / "evolved-low.h5"), "--trace", str(held_out), "--draws", "1",
         "--out", str(folder / "partners-low.h5"), "--quiet"],
        ["replay", "--baseline", "wave", "--trace", str(held_out), "--out",
         str(folder / "partners-low-wave.h5"), "--quiet"],
    ]
    for args in commands:
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
    return folder


def test_report_writes_valid_figures_and_pages(runner, pipeline, tmp_path):
    out = tmp_path / "report"
    result = runner.invoke(app, ["report", str(pipeline), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert set(summary["figures"]) == set(FIGURES)  # every figure: the folder has everything
    for name in summary["figures"].values():
        data = (out / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE)
        with Image.open(out / name) as image:
            image.verify()
    page = (out / "index.html").read_text()
    referenced = re.findall(r"""(?:src|href)=['"]([^'"]+)['"]""", page)
    assert summary["animations"] == {"low": "replay-low.gif"}
    table = summary["generalisation"]
    assert [(r["set"], r["robot"], r["traces"]) for r in table] == [
        ("low/held-out", "evolved-low", 2), ("low/held-out", "wave", 2)]
    assert table[0]["fresh_draws"] == 1 and 0 <= table[1]["win_rate"] <= 1
    assert "Generalisation" in page and "low/held-out" in (out / "report.md").read_text()
    assert sorted(referenced) == sorted([*summary["figures"].values(), "replay-low.gif"])
    assert all((out / ref).is_file() for ref in referenced)
    markdown = (out / "report.md").read_text()
    assert all(f"]({name})" in markdown for name in summary["figures"].values())
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_the_ball_height_figure_draws_the_games_not_the_no_ball_replay(pipeline):
    """The --no-ball replay parks the ball on the floor for its whole length: it is no game,
    and drawn beside the games it read as an evolved robot whose ball lay on the floor."""
    found = collect(pipeline)
    every = found.replays["low"]
    drawn = height_replays(found, "low")
    assert any(not r.with_ball for r in every)
    assert [r.controller for r in drawn] == ["anc", "straight", "wave"]
    assert all(r.with_ball for r in drawn)


def test_report_names_the_experiment_and_the_findings(runner, pipeline, tmp_path):
    result = runner.invoke(app, ["report", str(pipeline), "--out", str(tmp_path), "--json"])
    summary = json.loads(result.output)
    (row,) = summary["experiments"]
    assert row["trace"] == "low" and row["evaluations"] == 4
    assert row["straight_outcome"] and row["wave_outcome"]
    assert row["fresh_wins"] in ("0/2", "1/2", "2/2")
    assert 0.0 <= row["intrinsic_share"] <= 1.0 and 0.0 <= row["wave_activity"] <= 0.5
    claims = [f["claim"] for f in summary["findings"]]
    assert any("lifts the ball out" in c for c in claims)
    lifts = next(f for f in summary["findings"] if "lifts the ball out" in f["claim"])
    assert "of 2 fresh noise draws" in lifts["measured"]
    high = [f for f in summary["findings"] if "markedly less" in f["claim"]][0]
    assert high["holds"] is None  # no high-trace run in this folder: not measured, not guessed
    idle = [f for f in summary["findings"] if f["claim"].startswith("With no ball")][0]
    assert "no-ball replays (low)" in idle["measured"] and idle["holds"] is not None


def test_report_table_on_stdout(runner, pipeline, tmp_path):
    result = runner.invoke(app, ["report", str(pipeline), "--out", str(tmp_path)])
    assert result.exit_code == 0
    assert "experiments" in result.output and "paper's findings" in result.output


def test_report_default_out_is_inside_the_folder(runner, pipeline):
    result = runner.invoke(app, ["report", str(pipeline), "--quiet"])
    assert result.exit_code == 0 and result.output == ""
    assert (pipeline / "report" / "index.html").is_file()


def test_report_of_an_empty_folder_has_no_figures(runner, tmp_path):
    result = runner.invoke(app, ["report", str(tmp_path), "--out", str(tmp_path / "r"),
                                 "--json"])
    assert result.exit_code == 0
    assert json.loads(result.output)["figures"] == {}


def test_report_refuses_a_corrupt_artefact(runner, tmp_path):
    (tmp_path / "broken.h5").write_bytes(b"not hdf5")
    result = runner.invoke(app, ["report", str(tmp_path), "--out", str(tmp_path / "r")])
    assert result.exit_code == 2
    assert "broken.h5" in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_report_refuses_a_missing_folder(runner, tmp_path):
    result = runner.invoke(app, ["report", str(tmp_path / "nope")])
    assert result.exit_code == 2 and "nope" in result.output


def test_report_shows_an_evolved_initiator_and_does_not_judge_the_wiring_by_it(
        runner, pipeline, tmp_path):
    """A busy-trace run with --initiator-gene beside the low run: the table gives each run's
    genes and 5-flop ball weight; the "ball calls the wave" finding shows the evolved robot's
    share and judges the wiring on the low robot."""
    folder = tmp_path / "both"
    shutil.copytree(pipeline, folder)
    trace = shutil.copy(ROOT / "traces" / "high.h5", tmp_path / "high.h5")
    for args in (["evolve", "--trace", str(trace), "--weights-dir", str(folder),
                  "--evaluations", "3", "--workers", "1", "--initiator-gene", "--out",
                  str(folder / "evolved-high.h5"), "--quiet"],
                 ["replay", str(folder / "evolved-high.h5"), "--out",
                  str(folder / "replay-high.h5"), "--quiet"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
    best = read_evolution(folder / "evolved-high.h5").state.parent
    summary = json.loads(runner.invoke(app, ["report", str(folder), "--out",
                                             str(tmp_path / "r"), "--json"]).output)
    rows = {row["trace"]: row for row in summary["experiments"]}
    assert (rows["high"]["genes"], rows["low"]["genes"]) == (193, 192)
    assert rows["high"]["ball_weight"] == abs(best[-1])
    assert rows["low"]["ball_weight"] == ControllerConfig.ball_weight
    calls = next(f for f in summary["findings"] if f["claim"].startswith("With the ball"))
    assert "high" in calls["measured"] and "not judged" in calls["measured"]
    fewer = next(f for f in summary["findings"] if "state 3, the wave" in f["claim"])
    assert "evolved its 5-flop ball weight" in fewer["measured"]
    assert "5-flop ball weight" in (tmp_path / "r" / "report.md").read_text()
    for name in ("evolved-low.h5", "replay-low.h5", "replay-low-noball.h5"):
        (folder / name).unlink()
    alone = json.loads(runner.invoke(app, ["report", str(folder), "--out",
                                           str(tmp_path / "r2"), "--json"]).output)
    calls = next(f for f in alone["findings"] if f["claim"].startswith("With the ball"))
    assert calls["holds"] is None and "not judged" in calls["measured"]
