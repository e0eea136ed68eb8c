"""The golden trajectory: the initial robot of seed 0 (golden nets, evaluation 0's noise) on
the shipped low trace cut to 240 ticks, every tick recorded. ``make golden`` rewrites it
(``python tests/golden_trajectory.py``); ``tests/test_replay_golden.py`` reproduces it."""

from __future__ import annotations

import dataclasses
import sys
import tempfile
from pathlib import Path

from anc_cli.config import ControllerConfig
from anc_cli.evolve.fitness import make_controller
from anc_cli.sim.episode import play_trace
from anc_cli.stages.evolve import initial_of, load_problem
from anc_cli.stages.replay import TrajectoryRecorder
from anc_cli.store.trace import read_trace, write_trace
from anc_cli.store.trajectory import write_trajectory

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"
TICKS = 240


def record(folder: Path):
    """Replay the golden case; (recorder, result, trace, problem)."""
    trace = read_trace(ROOT / "traces" / "low.h5")
    cut = dataclasses.replace(trace, move=trace.move[:TICKS], bend=trace.bend[:TICKS])
    path = write_trace(folder / "low-240.h5", cut, seed=1)
    problem, _ = load_problem((path,), GOLDEN, ControllerConfig(), seed=0)
    recorder = TrajectoryRecorder(controller := make_controller(problem, initial_of(problem), 0))
    result = play_trace(problem.trace, controller, recorder)
    return recorder, result, problem.trace


def main(out: Path = GOLDEN / "trajectory.h5") -> None:
    with tempfile.TemporaryDirectory() as folder:
        recorder, result, trace = record(Path(folder))
        write_trajectory(out, recorder.arrays(), result, trace, "anc", seed=0, inputs=[])
    print(f"wrote {out}: {result.summary()}")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main()
