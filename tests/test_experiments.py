"""The paper's experiments end to end (long: ``make test-long``; minutes on two cores).

With make all's climber and its 193 genes (SPEC's 192 and the initiator gene), for three
seeds: experiment 2, evolving on the passive (low) trace gives a robot that lifts the ball out,
where the initial chromosome does not; experiment 1, the robot evolved on the busy (high) trace
waves markedly less than the low-trace robot of its seed, by mean |u - 0.5| and by its share
of ticks in state 3, while the ball still rises (it stands still, for each of the three; before
the presets priced a win's time, seeds 1 and 2 learnt the fast lift). With SPEC's 192 genes and
the climber make all used before the initiator gene (seed 0) the busy-trace robot bent less
under 0.2.0's numerics, the share of ticks in state 3 the 5-flop's, the same for both; under
0.3.0's its low run does not win (xfail, strict).

Beside partners (issue 17), make all's partner robots, for seeds 0, 1 and 2: the passive
partners' robot wins at least 80 % of its held-out partners; the busy partners' robot does too
and waves markedly less on its held-out partners than the passive partners' robot (experiment
1 on partners never met).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from anc_cli.brain.controller import initiator_weight
from anc_cli.config import ControllerConfig
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.presets import PRESETS
from anc_cli.evolve.stop import StopRule
from anc_cli.stages.evolve import EvolveRequest, evolve_experiment
from anc_cli.stages.partners import play_set, trace_set
from anc_cli.stages.replay import evolved_robot, fresh_figures, replay_evolved
from anc_cli.store.evolution import read_evolution

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"
# make all's runs: anc evolve --preset low (experiment 2) and --preset high (experiment 1:
# heights to 1 cm, the parent replayed beside its mutants), the initiator gene evolved, the
# touch gene and the latch, the bend-seconds saved at their rate and a price on a win's time
LOW_CLIMBER, MAKE_ALL, LOW_BUDGET = PRESETS["low"].configs()
HIGH_CLIMBER, _, HIGH_BUDGET = PRESETS["high"].configs()
CLIMBER = {"win_height": "exit", "effort_cost": 0.02}  # the presets' scoring before the clock
# SPEC's 192 genes (the 5-flop's ball weight fixed), with the climber make all used before the
# initiator gene: on both traces, mutants against the parent's stored score (the paper's rule),
# the low run's climbs started again as --preset low's are
SPEC = ControllerConfig()
SPEC_CLIMBERS = {"low": EvolveConfig(restart_unwon=LOW_CLIMBER.restart_unwon, **CLIMBER),
                 "high": EvolveConfig(resolution=0.01, **CLIMBER)}
SEEDS = [0, 1, 2]
FRESH_DRAWS = 12  # make all's DRAWS

pytestmark = pytest.mark.long


def evolve(trace: str, seed: int, out: Path, stop: StopRule, climber: EvolveConfig,
           controller: ControllerConfig) -> dict:
    request = EvolveRequest(traces=(ROOT / "traces" / trace,), weights_dir=GOLDEN, out=out,
                            seed=seed, workers=2, stop=stop, evolve=climber,
                            controller=controller)
    return evolve_experiment(request)


@pytest.fixture(scope="module")
def evolved(tmp_path_factory):
    """``evolved(trace, seed[, controller])`` -> (artefact, summary) of make all's run (or
    of one with that controller config), made once a module."""
    folder, made = tmp_path_factory.mktemp("runs"), {}

    def run(trace: str, seed: int, controller: ControllerConfig = MAKE_ALL
            ) -> tuple[Path, dict]:
        key = trace, seed, controller.initiator_gene
        if key not in made:
            out = folder / f"{trace}-{seed}-{controller.initiator_gene}.h5"
            stop, climber = {"low": (LOW_BUDGET, LOW_CLIMBER),
                             "high": (HIGH_BUDGET, HIGH_CLIMBER)}[trace]
            if not controller.initiator_gene:
                climber = SPEC_CLIMBERS[trace]
            made[key] = out, evolve(f"{trace}.h5", seed, out, stop, climber, controller)
        return made[key]
    return run


def wins_on_fresh_noise(artefact: Path, accepted: int | None = None) -> dict:
    """The best (or the accepted-th) chromosome on the fresh draws the report shows."""
    chosen = evolved_robot(artefact, accepted=accepted)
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


@pytest.mark.parametrize("seed", SEEDS)
def test_experiment_1_the_high_trace_robot_waves_less(seed, evolved):
    """Markedly less wave, by mean |u - 0.5| and by the share of ticks in state 3, than the
    low-trace robot of the same seed, while the ball still rises, on the run's own noise and
    on fresh draws."""
    (low, _), (high, summary) = evolved("low", seed), evolved("high", seed)
    low_robot, high_robot = replay_evolved(low).summary, replay_evolved(high).summary
    fresh, low_fresh = wins_on_fresh_noise(high), wins_on_fresh_noise(low)
    weights = [initiator_weight(read_evolution(run).state.parent[-1]) for run in (low, high)]
    print(f"seed {seed}: wave {high_robot['wave_activity']:.3f} against "
          f"{low_robot['wave_activity']:.3f}, state-3 share {high_robot['wave_share']:.3f} "
          f"against {low_robot['wave_share']:.3f} (5-flop ball weights {weights[1]:.3f} and "
          f"{weights[0]:.3f}); rise {high_robot['rise_m']:.3f} m; fresh draws: "
          f"{fresh['fresh_wins']} of {FRESH_DRAWS} won, mean rise "
          f"{fresh['fresh_mean_rise_m']:.3f} m, wave {fresh['fresh_mean_wave_activity']:.3f} "
          f"against {low_fresh['fresh_mean_wave_activity']:.3f}; {summary['accepted']} "
          "accepted")
    assert high_robot["won"] and high_robot["rise_m"] > 0.3
    assert high_robot["wave_activity"] <= 2 / 3 * low_robot["wave_activity"]
    assert high_robot["wave_share"] <= 2 / 3 * low_robot["wave_share"]
    assert fresh["fresh_mean_rise_m"] > 0.3
    assert fresh["fresh_mean_wave_activity"] <= 2 / 3 * low_fresh["fresh_mean_wave_activity"]


@pytest.mark.xfail(
    reason="not under 0.3.0's numerics (measured 2026-12-22): seed 0's low run with SPEC's 192 "
           "genes and --preset low's restarts wins in none of its 5 climbs (best rise 0.432 m), "
           "and the busy-trace robot bends 0.185 against its 0.268 (69 %, not at most 67 %): "
           "docs/experiments.md",
    strict=True)
def test_with_specs_192_genes_only_the_bending_differs(evolved):
    """SPEC's chromosome and the paper's stored rule, seed 0: the busy-trace robot bends
    markedly less (it parks its bump beyond its top), but with the 5-flop's ball weight fixed
    the touching ball calls state 3 in every cycle for both robots, so the share of ticks in
    state 3 cannot differ."""
    (low, _), (high, _) = evolved("low", 0, SPEC), evolved("high", 0, SPEC)
    low_robot, high_robot = replay_evolved(low).summary, replay_evolved(high).summary
    print(f"SPEC, seed 0: wave {high_robot['wave_activity']:.3f} against "
          f"{low_robot['wave_activity']:.3f}, state-3 share {high_robot['wave_share']:.3f} "
          f"against {low_robot['wave_share']:.3f}")
    assert low_robot["won"] and high_robot["won"]
    assert read_evolution(high).layout.size == 192
    assert high_robot["wave_activity"] <= 2 / 3 * low_robot["wave_activity"]
    assert min(low_robot["wave_share"], high_robot["wave_share"]) > 0.9


# make all's partner robots (anc evolve --preset partners): up to 400 mutants against the 12
# training partners (8 bots, 4 games by hand), with the touch gene, the latch and the
# initiator gene from 0, the touch and W3 steps widening after every 25 mutants without a
# better score, a win's effort gain to 1 cm, a climb that has won no game after 150 mutants
# started again, four mutants a generation, and the run ended once its parent scores the
# most any robot can
PARTNER_CLIMBER, PARTNER_CONTROLLER, PARTNER_BUDGET = PRESETS["partners"].configs()
HELD_OUT_DRAWS = 2  # make all's partner replays' --draws
HELD_OUT_BAR = 0.8  # issue 17: at least this share of the held-out partners won


@pytest.fixture(scope="module")
def partner_robot(tmp_path_factory):
    """``partner_robot(experiment, seed)`` -> the run against ``traces/<experiment>/train``
    (made once a module) and its games against ``traces/<experiment>/held-out``."""
    folder, made = tmp_path_factory.mktemp("partners"), {}

    def run(experiment: str, seed: int) -> tuple[Path, dict]:
        if (experiment, seed) not in made:
            out = folder / f"{experiment}-{seed}.h5"
            request = EvolveRequest(traces=trace_set([ROOT / "traces" / experiment / "train"]),
                                    weights_dir=GOLDEN, out=out, seed=seed, workers=2,
                                    stop=PARTNER_BUDGET, evolve=PARTNER_CLIMBER,
                                    controller=PARTNER_CONTROLLER)
            evolve_experiment(request)
            held_out = play_set(trace_set([ROOT / "traces" / experiment / "held-out"]),
                                artefact=out, draws=HELD_OUT_DRAWS)
            made[experiment, seed] = out, held_out
        return made[experiment, seed]
    return run


@pytest.mark.parametrize("seed", SEEDS)
def test_the_low_partner_robot_wins_the_partners_it_never_met(seed, partner_robot):
    """Issue 17's bar: at least 80 % of the 20 held-out low partners (16 bots, 4 games played
    by hand) won, on the run's noise and on fresh draws, for seeds 0, 1 and 2."""
    _, held_out = partner_robot("low", seed)
    lost = [Path(g["trace"]).stem for g in held_out["games"] if g["outcome"] != "won"]
    print(f"seed {seed}: {held_out['wins']} of {held_out['traces']} held-out partners won "
          f"({held_out['fresh_wins']} of {held_out['traces'] * HELD_OUT_DRAWS} on fresh "
          f"draws); lost {lost}")
    assert held_out["win_rate"] >= HELD_OUT_BAR
    assert held_out["fresh_win_rate"] >= HELD_OUT_BAR


@pytest.mark.parametrize("seed", SEEDS)
def test_the_high_partner_robot_wins_the_partners_it_never_met(seed, partner_robot):
    """At least 80 % of the 20 held-out high partners won, on the run's noise and on fresh
    draws."""
    _, held_out = partner_robot("high", seed)
    print(f"seed {seed}: {held_out['wins']} of {held_out['traces']} held-out high partners "
          f"won ({held_out['fresh_wins']} on fresh draws)")
    assert held_out["win_rate"] >= HELD_OUT_BAR
    assert held_out["fresh_win_rate"] >= HELD_OUT_BAR


def mean_wave(held_out: dict) -> float:
    """Mean |u - 0.5| over a set's games (on the run's noise)."""
    return sum(g["wave_activity"] for g in held_out["games"]) / len(held_out["games"])


@pytest.mark.parametrize("seed", SEEDS)
def test_experiment_1_holds_on_partners_the_robots_never_met(seed, partner_robot):
    """Experiment 1 on held-out partners: the robot evolved beside busy partners waves
    markedly less (at most 2/3) on its held-out partners than the low-partner robot of its
    seed on theirs."""
    (_, low), (_, high) = partner_robot("low", seed), partner_robot("high", seed)
    print(f"seed {seed}: wave {mean_wave(high):.3f} against {mean_wave(low):.3f}")
    assert mean_wave(high) <= 2 / 3 * mean_wave(low)
