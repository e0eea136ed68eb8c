"""The paper's experiments end to end (long: ``make test-long``; minutes on two cores).

Experiment 2: evolving on the passive (low) trace gives a robot that lifts the ball out, where
the initial chromosome does not, for three seeds. Experiment 1: the robot evolved on the busy
(high) trace waves markedly less than the low-trace robot of its seed while the ball still
rises, for seeds 0 and 1; seed 2's learns the fast lift instead (xfail, strict).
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
CLIMBER = {"win_height": "exit", "effort_cost": 0.02}  # make all's CLIMBER, both experiments
HIGH_CLIMBER = EvolveConfig(resolution=0.01, **CLIMBER)
LOW_CLIMBER = EvolveConfig(**CLIMBER)
SEEDS = [0, 1, 2]
FRESH_DRAWS = 12  # make all's DRAWS

pytestmark = pytest.mark.long


def evolve(trace: str, seed: int, out: Path, stop: StopRule, climber: EvolveConfig) -> dict:
    request = EvolveRequest(trace=ROOT / "traces" / trace, weights_dir=GOLDEN, out=out,
                            seed=seed, workers=2, stop=stop, evolve=climber)
    return evolve_experiment(request)


@pytest.fixture(scope="module")
def evolved(tmp_path_factory):
    """``evolved(trace, seed)`` -> (artefact, summary) of make all's run, made once a module."""
    folder, made = tmp_path_factory.mktemp("runs"), {}

    def run(trace: str, seed: int) -> tuple[Path, dict]:
        if (trace, seed) not in made:
            out = folder / f"{trace}-{seed}.h5"
            stop, climber = {"low": (LOW_BUDGET, LOW_CLIMBER),
                             "high": (HIGH_BUDGET, HIGH_CLIMBER)}[trace]
            made[trace, seed] = out, evolve(f"{trace}.h5", seed, out, stop, climber)
        return made[trace, seed]
    return run


def wins_on_fresh_noise(artefact: Path, accepted: int | None = None) -> dict:
    """The best (or the accepted-th) chromosome on the fresh draws the report shows."""
    chosen = evolved_replay(artefact, accepted=accepted)
    return fresh_figures(chosen.problem, chosen.genes, FRESH_DRAWS)


@pytest.mark.parametrize("seed", SEEDS)
def test_experiment_2_the_low_trace_robot_learns_to_lift_the_ball_out(seed, evolved):
    out, summary = evolved("low", seed)
    print(f"seed {seed}: first win at evaluation {summary['first_win_evaluation']}, "
          f"{summary['evaluations']} evaluations, {summary['accepted']} accepted")
    assert not summary["initial_won"] and summary["won"]
    replayed = replay_evolved(out).summary
    assert replayed["won"] and replayed["fitness"] == summary["best_fitness"]
    fresh = wins_on_fresh_noise(out)["fresh_wins"]
    initial = wins_on_fresh_noise(out, accepted=0)["fresh_wins"]
    print(f"seed {seed}: wins {fresh} of {FRESH_DRAWS} fresh noise draws (initial: {initial})")
    assert fresh >= FRESH_DRAWS // 3 > initial  # learnt, not one lucky draw


@pytest.mark.parametrize("seed", [0, 1, pytest.param(2, marks=pytest.mark.xfail(
    reason="seed 2's busy-trace robot learns the low robot's fast lift (wave 0.254 against "
           "0.252): it costs 0.64 bend-seconds, about what waiting for the human costs (README)",
    strict=True))])
def test_experiment_1_the_high_trace_robot_waves_less(seed, evolved):
    """Markedly less wave (mean |u - 0.5|) than the low-trace robot of the same seed, while
    the ball still rises, on the run's own noise and on fresh draws. (The share of ticks in
    state 3 is 1.0 for both by the 5-flop's fixed wiring: README.)"""
    (low, _), (high, summary) = evolved("low", seed), evolved("high", seed)
    low_robot, high_robot = replay_evolved(low).summary, replay_evolved(high).summary
    fresh = wins_on_fresh_noise(high)
    print(f"seed {seed}: wave {high_robot['wave_activity']:.3f} against "
          f"{low_robot['wave_activity']:.3f}; rise {high_robot['rise_m']:.3f} m; fresh draws: "
          f"{fresh['fresh_wins']} of {FRESH_DRAWS} won, mean rise "
          f"{fresh['fresh_mean_rise_m']:.3f} m; {summary['accepted']} accepted")
    assert high_robot["won"] and high_robot["rise_m"] > 0.3
    assert high_robot["wave_activity"] <= 2 / 3 * low_robot["wave_activity"]
    assert fresh["fresh_mean_rise_m"] > 0.3
