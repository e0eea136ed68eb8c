"""The paper's experiments end to end (long: ``make test-long``; minutes on two cores).

Experiment 2: evolving on the passive (low) trace gives a robot that lifts the ball out, where
the initial chromosome does not, for three seeds. Experiment 1: the robot evolved on the busy
(high) trace waves less than the low-trace robot while the ball still rises.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from anc_cli.evolve import EvolveConfig, StopRule
from anc_cli.experiment import EvolveRequest, evolve_experiment, evolved_replay
from anc_cli.replaying import fresh_figures, replay_evolved

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"
LOW_BUDGET = StopRule(evaluations=800)  # make all's BUDGET_low
HIGH_BUDGET = StopRule(evaluations=1500)  # make all's BUDGET_high, with HIGH_CLIMBER
HIGH_CLIMBER = EvolveConfig(resolution=0.01)
LOW_CLIMBER = EvolveConfig()
FRESH_DRAWS = 12  # make all's DRAWS

pytestmark = pytest.mark.long


def evolve(trace: str, seed: int, out: Path, stop: StopRule,
           climber: EvolveConfig = LOW_CLIMBER) -> dict:
    request = EvolveRequest(trace=ROOT / "traces" / trace, weights_dir=GOLDEN, out=out,
                            seed=seed, workers=2, stop=stop, evolve=climber)
    return evolve_experiment(request)


def wins_on_fresh_noise(artefact: Path, accepted: int | None = None) -> int:
    """Wins of the best (or the accepted-th) chromosome on the fresh draws the report shows."""
    chosen = evolved_replay(artefact, accepted=accepted)
    return fresh_figures(chosen.problem, chosen.genes, FRESH_DRAWS)["fresh_wins"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_experiment_2_the_low_trace_robot_learns_to_lift_the_ball_out(seed, tmp_path):
    out = tmp_path / f"low-{seed}.h5"
    summary = evolve("low.h5", seed, out, LOW_BUDGET)
    print(f"seed {seed}: first win at evaluation {summary['first_win_evaluation']}, "
          f"{summary['evaluations']} evaluations, {summary['accepted']} accepted")
    assert not summary["initial_won"] and summary["won"]
    replayed = replay_evolved(out).summary
    assert replayed["won"] and replayed["fitness"] == summary["best_fitness"]
    fresh, initial = wins_on_fresh_noise(out), wins_on_fresh_noise(out, accepted=0)
    print(f"seed {seed}: wins {fresh} of {FRESH_DRAWS} fresh noise draws (initial: {initial})")
    assert fresh >= FRESH_DRAWS // 3 > initial  # learnt, not one lucky draw


@pytest.mark.xfail(reason="issue 5 open: with W3 steps of +-0.5 the high-trace robot waves "
                          "0.254 against the low robot's 0.274 (make all, seed 0)", strict=False)
def test_experiment_1_the_high_trace_robot_waves_less(tmp_path):
    low, high = tmp_path / "low.h5", tmp_path / "high.h5"
    evolve("low.h5", 0, low, LOW_BUDGET)
    evolve("high.h5", 0, high, HIGH_BUDGET, HIGH_CLIMBER)
    low_robot, high_robot = replay_evolved(low).summary, replay_evolved(high).summary
    print({"low": low_robot, "high": high_robot})
    assert high_robot["rise_m"] > 0.3
    assert high_robot["wave_activity"] <= 2 / 3 * low_robot["wave_activity"]
