"""A run below the bar says so: its summary, its last line and ``anc report`` name how many
of its training partners its robot wins (the passive partners' search that stalled on a seed
outside the repository looked like any other run)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from anc_cli.brain.controller import NETS
from anc_cli.cli import app
from anc_cli.stages.verdict import PARTNER_BAR, below_bar, training_line

ROOT = Path(__file__).parent.parent
PASSIVE = [ROOT / "traces" / "low" / "train" / f"bot-10{k}.h5" for k in (1, 2)]


@pytest.mark.parametrize(("wins", "partners", "line"), [
    (12, 12, "won 12 of 12 training partners"),
    (10, 12, "won 10 of 12 training partners"),
    (9, 12, "won 9 of 12 training partners: below the bar (80 % of them)"),
    (0, 12, "won 0 of 12 training partners: below the bar (80 % of them)"),
    (1, 1, "won its training partner"),
    (0, 1, "did not win its training partner: below the bar"),
])
def test_the_line_says_the_wins_and_the_bar(wins, partners, line):
    assert training_line(wins, partners) == line
    assert below_bar(wins, partners) == (wins < PARTNER_BAR * partners) == ("below" in line)


@pytest.fixture(scope="module")
def stalled(tmp_path_factory) -> tuple[Path, str]:
    """A one-mutant run against two passive partners, which seed 0's first robot does not
    win (the golden nets beside it in its folder); the run's file and its CLI output."""
    from typer.testing import CliRunner

    folder = tmp_path_factory.mktemp("stalled")
    for net in NETS:
        shutil.copy(ROOT / "tests" / "golden" / f"{net}.h5", folder / f"{net}.h5")
    out = folder / "evolved-passive.h5"
    args = ["evolve", *[a for p in PASSIVE for a in ("--trace", str(p))], "--weights-dir",
            str(folder), "--evaluations", "1", "--workers", "1", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out, result.stdout


def test_a_run_below_the_bar_ends_with_the_line_that_says_so(runner, stalled, tmp_path):
    out, output = stalled
    lines = output.strip().splitlines()
    assert lines[-1] == f"{out}: won 0 of 2 training partners: below the bar (80 % of them)"
    quiet = runner.invoke(app, ["evolve", *[a for p in PASSIVE for a in ("--trace", str(p))],
                                "--weights-dir", str(out.parent), "--evaluations", "1",
                                "--out", str(tmp_path / "again.h5"), "--quiet"])
    assert quiet.exit_code == 0 and "below the bar" in quiet.stdout  # said even when quiet
    again = runner.invoke(app, ["info", str(out), "--json"])
    summary = json.loads(again.stdout)["summary"]
    assert summary["below_bar"] is True and summary["partner_wins"] == 0
    assert summary["training"] == "won 0 of 2 training partners: below the bar (80 % of them)"


def test_the_report_flags_a_run_below_the_bar_last(runner, stalled, tmp_path):
    out, _ = stalled
    made = runner.invoke(app, ["report", str(out.parent), "--out", str(tmp_path / "r"),
                               "--json"])
    assert made.exit_code == 0, made.output
    assert json.loads(made.stdout)["below_bar"] == [
        f"{out.name}: won 0 of 2 training partners: below the bar (80 % of them)"]
    shown = runner.invoke(app, ["report", str(out.parent), "--out", str(tmp_path / "r")])
    assert shown.stdout.strip().splitlines()[-1].endswith("below the bar (80 % of them)")
    assert "## Runs below the bar" in (tmp_path / "r" / "report.md").read_text()
    assert "class='below-bar'" in (tmp_path / "r" / "index.html").read_text()
