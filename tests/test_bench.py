"""Every benchmark runs: each ``bench/*.py`` in its quick mode (the same code path, played
briefly), so a change that breaks one fails here, not months later in ``make bench``.

What is checked is that each runs to its end and prints the lines ``docs/speed.md`` reads;
its figures are not judged (a quick run's times mean nothing, and speed is never asserted in
a test).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
BENCHES = sorted((ROOT / "bench").glob("*.py"))

# the lines each benchmark must print (the bars' and the docs' figures), by script
EXPECTED = {
    "evolve.py": ("evaluation/physics ratio: ", "workers 2/1 ratio (children 2): ",
                  "two cores' ceiling", "racing against 4 partners", "following (one trace",
                  "tick cost per joint", "one tick, us: physics"),
    "learn.py": ("player 1: ", "learn on (low): games 1-2 won", "games saved 2/2"),
    "learning_job.py": ("learning job, 1 games: ", "learning job, 8 games: ",
                        "evaluations/s/core (live job, 4 games): ",
                        "evaluations/s/core (2 jobs at once on 2 workers"),
    "nets.py": ("world tick (12 physics substeps)", "presence net 48-8-1", "5-flop tick"),
    "serve.py": ("players 2: tick interval p99", "games saved 2/2"),
    "world.py": ("control ticks/s", "ratio full tick / bare steps"),
}


def run_quick(script: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(script), "--quick"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_every_benchmark_is_checked():
    assert sorted(EXPECTED) == [path.name for path in BENCHES]


@pytest.mark.parametrize("script", BENCHES, ids=lambda path: path.name)
def test_benchmark_runs_quick(script: Path):
    done = run_quick(script)
    assert done.returncode == 0, done.stderr[-3000:]
    for line in EXPECTED[script.name]:
        assert line in done.stdout, f"{script.name} printed no {line!r}:\n{done.stdout}"

