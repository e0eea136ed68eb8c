"""The autonomous neural controller in the world: default mode, the ball's call, bookkeeping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from anc_cli.brain.controller import DEFAULT, INTRINSIC, MODULES, WAVE, NeuralController
from anc_cli.brain.genome import GeneLayout, initial_chromosome
from anc_cli.config import ControllerConfig, WorldConfig
from anc_cli.evolve.fitness import evaluate_fresh
from anc_cli.sim.world import World, default_ball_start
from anc_cli.stages.evolve import initial_of, layout_of, load_problem
from anc_cli.store.weights import load_brain

GOLDEN = Path(__file__).parent / "golden"
CFG = WorldConfig()


@pytest.fixture(scope="module")
def brain():
    return load_brain(GOLDEN, CFG)[0]


def initial(brain, seed=0):
    return initial_chromosome(GeneLayout.for_robot(), brain.wave.weights[0],
                              np.random.default_rng(seed))


FIXED = ControllerConfig()  # SPEC's wiring: the 5-flop's ball weight is not a gene


def run(brain, world: World, seconds: float, seed: int = 0, genes=None,
        cfg: ControllerConfig = FIXED):
    genes = initial(brain) if genes is None else genes
    controller = NeuralController(brain, genes, CFG, cfg, np.random.default_rng(seed))
    ticks, tops = [], []
    for _ in range(int(seconds / CFG.control_dt)):
        world.step(controller.act(world))
        ticks.append(controller.last)
        tops.append(world.robot_top())
    return ticks, np.array(tops)


def cycle_states(ticks, period=30):
    return np.array([t.behaviour for t in ticks[period - 1::period] if t.behaviour >= 0])


def test_default_mode_with_no_ball(brain):
    """Ball far away: state 1 wins most 5-flop cycles, not all, and the robot stays upright."""
    far = World(CFG, ball_start=(CFG.arena_left + 0.2, CFG.arena_height - 0.2))
    ticks, tops = run(brain, far, 60.0)
    states = cycle_states(ticks)
    share = np.bincount(states, minlength=5) / len(states)
    assert share.argmax() == DEFAULT and 0.5 < share[DEFAULT] < 0.97
    assert all(t.presence < 0.5 for t in ticks)
    assert tops.min() > 0.97 * CFG.robot_height  # upright the whole minute
    assert np.all(np.isfinite(tops))


def test_the_touching_ball_calls_the_wave(brain):
    """Ball pinned against the body: state 3 wins most cycles and the muscles take the wave."""
    touching = World(CFG, ball_start=default_ball_start(CFG))
    ticks, _ = run(brain, touching, 20.0)
    states = cycle_states(ticks)
    assert np.mean(states == WAVE) > 0.9
    waving = [t for t in ticks if t.behaviour == WAVE]
    assert all(np.array_equal(t.outputs, t.wave) for t in waving)
    assert ticks[0].presence > 0.5  # (the wave may bend the body away from the pinned ball)


def test_every_module_reports_its_activity_and_the_flops_never_rest(brain):
    far = World(CFG, ball_start=(CFG.arena_left + 0.2, CFG.arena_height - 0.2))
    ticks, _ = run(brain, far, 5.0)
    assert set(ticks[0].activity) == set(MODULES)
    for module in INTRINSIC:
        assert min(t.activity[module] for t in ticks) > 0.5  # burning energy, no stimulus
    assert max(t.activity["presence"] for t in ticks) < 0.5


def test_the_same_seed_gives_the_same_commands(brain):
    runs = []
    for _ in range(2):
        ticks, _ = run(brain, World(CFG, ball_start=default_ball_start(CFG)), 3.0, seed=4)
        runs.append(np.array([t.outputs for t in ticks]))
    assert np.array_equal(runs[0], runs[1])


def with_initiator(brain, ball_weight: float) -> np.ndarray:
    return np.append(initial(brain), ball_weight)


def test_the_initiator_gene_at_the_fixed_weight_is_the_fixed_controller(brain):
    """193 genes, the last at +- ControllerConfig.ball_weight (the gene is the weight's
    magnitude): the same robot to the bit."""
    extended, weight = ControllerConfig(initiator_gene=True), ControllerConfig.ball_weight
    runs = [run(brain, World(CFG, ball_start=default_ball_start(CFG)), 3.0, seed=4,
                genes=genes, cfg=cfg)[0]
            for genes, cfg in ((None, ControllerConfig()),
                               (with_initiator(brain, weight), extended),
                               (with_initiator(brain, -weight), extended))]
    for other in runs[1:]:
        assert np.array_equal([t.outputs for t in runs[0]], [t.outputs for t in other])
        assert [t.behaviour for t in runs[0]] == [t.behaviour for t in other]


def test_an_initiator_gene_at_zero_leaves_the_touching_ball_to_the_default_mode(brain):
    """The 5-flop's ball weight evolved to 0: the touching ball no longer calls the wave, and
    the default state wins most cycles as it does with no ball."""
    touching = World(CFG, ball_start=default_ball_start(CFG))
    ticks, tops = run(brain, touching, 20.0, genes=with_initiator(brain, 0.0),
                      cfg=ControllerConfig(initiator_gene=True))
    assert all(t.presence > 0.5 for t in ticks)
    states = cycle_states(ticks)
    assert np.mean(states == DEFAULT) > 0.5 and np.mean(states == WAVE) < 0.4


def test_a_chromosome_of_the_wrong_length_is_refused(brain):
    with pytest.raises(ValueError, match="192 genes"):
        NeuralController(brain, np.zeros(100), CFG, ControllerConfig(),
                         np.random.default_rng(0))
    with pytest.raises(ValueError, match="193 genes"):
        NeuralController(brain, initial(brain), CFG, ControllerConfig(initiator_gene=True),
                         np.random.default_rng(0))


@pytest.mark.parametrize(("command", "outcome"), [("right", "won"), ("stop", None),
                                                  ("left", "lost")])
def test_a_hand_made_w3_decides_the_low_trace_game(command, outcome):
    """The game can be learnt reliably: a W3 whose every row favours *right* (by 1) lifts the
    ball out on every noise draw, *stop* holds it, *left* drops it. The pretrained wave genes
    stay; evolution has such a W3 to find."""
    problem, _ = load_problem((GOLDEN.parent.parent / "traces" / "low.h5",), GOLDEN,
                              ControllerConfig(), seed=0)
    layout = layout_of(problem)
    blocks = layout.unravel(initial_of(problem))
    favoured = ["left", "stop", "right"].index(command)
    blocks["w3"] = np.where(np.arange(3) == favoured, 0.5, -0.5) * np.ones((16, 1))
    genes = layout.ravel(blocks)
    outcomes = {evaluate_fresh(problem, genes, draw).outcome for draw in range(3)}
    assert outcomes == {outcome}


def test_the_touch_gene_holds_the_wave_until_the_ball_is_pressed_into_the_body(brain):
    """With the touch gene at its starting threshold, a pinned ball (the shipped low trace
    before its release) seldom starts the wave; once the wall presses the released ball into
    the body, it does, most cycles. Without the gene the wave runs from the first cycle."""
    from anc_cli.store.trace import read_trace

    trace = read_trace(GOLDEN.parent.parent / "traces" / "low.h5")
    touch = ControllerConfig(touch_gene=True)
    layout = GeneLayout.for_robot(touch_gene=True)
    genes = initial_chromosome(layout, brain.wave.weights[0], np.random.default_rng(0),
                               touch_threshold=touch.touch_threshold)
    shares = {}
    for name, cfg, chromosome in (("touch", touch, genes), ("spec", FIXED, initial(brain))):
        controller = NeuralController(brain, chromosome, CFG, cfg, np.random.default_rng(3))
        states = np.array(_behaviours(trace, controller))[29::30]
        cut = trace.release_tick // 30
        shares[name] = (np.mean(states[1:cut] == WAVE), np.mean(states[cut + 1:] == WAVE))
    assert shares["touch"][0] < 0.2 < 0.6 < shares["touch"][1]
    assert shares["spec"][0] > 0.6


def test_the_touch_drive_is_gain_times_the_sum_above_the_threshold(brain):
    """The 5-flop's input weights a controller with the touch gene (threshold 3.65, SPEC's
    fixed ball weight 0.2, gain 3) builds: drive from (1, p, sum(s))."""
    layout = GeneLayout.for_robot(touch_gene=True)
    genes = initial_chromosome(layout, brain.wave.weights[0], np.random.default_rng(0),
                               touch_threshold=3.65)
    controller = NeuralController(brain, genes, CFG, ControllerConfig(touch_gene=True),
                                  np.random.default_rng(0))
    drive = np.array([1.0, 0.9, 3.8]) @ controller.flop5.input_weights
    assert drive[WAVE] == pytest.approx(0.2 * 0.9 + 3.0 * (3.8 - 3.65))
    assert drive[DEFAULT] == 0.03 and drive[[1, 3, 4]].tolist() == [0.0, 0.0, 0.0]


def _behaviours(trace, controller) -> list[int]:
    """The latched 5-flop state of every tick of a game on ``trace``."""
    from anc_cli.sim.episode import play_trace

    seen: list[int] = []
    play_trace(trace, controller, lambda world, outputs, action: seen.append(
        controller.last.behaviour))
    return seen


def test_the_latch_keeps_a_started_wave_going(brain):
    """A robot that waits for the release (touch gene) and then runs its bump up (every W3 row
    says right), on a held-out partner: without the latch its 5-flop falls back to the default
    mode in the middle of the lift and the straightened body drops the ball; with the latch
    (the latched wave state into neuron 3) it keeps waving, more of the cycles, and wins."""
    from anc_cli.sim.episode import play_trace
    from anc_cli.store.trace import read_trace

    trace = read_trace(GOLDEN.parent.parent / "traces" / "low" / "held-out" / "bot-151.h5")
    layout = GeneLayout.for_robot(touch_gene=True)
    blocks = layout.unravel(initial_chromosome(layout, brain.wave.weights[0],
                                               np.random.default_rng(0), touch_threshold=3.65))
    blocks["w3"] = np.tile([0.0, 0.0, 3.0], (16, 1))
    genes = layout.ravel(blocks)
    games = {}
    for latch in (0.0, 1.0):
        cfg = ControllerConfig(touch_gene=True, latch_weight=latch)
        controller = NeuralController(brain, genes, CFG, cfg, np.random.default_rng(3))
        assert controller.flop5.input_weights.shape == ((4, 5) if latch else (3, 5))
        states = np.array(_behaviours(trace, controller))[29::30]
        again = NeuralController(brain, genes, CFG, cfg, np.random.default_rng(3))
        games[latch] = (play_trace(trace, again).outcome,
                        np.mean(states[trace.release_tick // 30 + 1:] == WAVE))
    assert games[0.0][0] != "won" and games[1.0][0] == "won"
    assert games[1.0][1] > games[0.0][1]


def test_experiment_1_in_short_the_initiator_weight_decides_the_waving_on_the_busy_trace():
    """In ``make test``, not only test-long (issue 20, item 2): on ``traces/high.h5`` one
    chromosome with its initiator weight at 0 bends not at all and still wins (the human lifts
    the ball), on two noise draws; at 0.2 it bends on both, so the first waves "markedly less"
    (at most 2/3 of it, the report's rule) while the ball still rises."""
    from anc_cli.evolve.fitness import play_scored
    from anc_cli.report.findings import MARKEDLY_LESS
    from anc_cli.sim.game import WON
    from anc_cli.store.trace import read_trace

    trace = read_trace(GOLDEN.parent.parent / "traces" / "high.h5")
    brain, _ = load_brain(GOLDEN, trace.world)
    make_all = ControllerConfig(initiator_gene=True)  # make all's --initiator-gene
    genes = initial_chromosome(GeneLayout.for_robot(initiator_gene=True),
                               brain.wave.weights[0], np.random.default_rng(2), ball_weight=0.2)
    games = {}
    for weight in (0.0, 0.2):
        genes[-1] = weight
        games[weight] = [play_scored(trace, NeuralController(
            brain, genes.copy(), trace.world, make_all, np.random.default_rng(100 + draw)), 0)
            for draw in range(2)]
    assert all(g.outcome == WON and g.wave_activity == 0.0 and g.rise > 0.7
               for g in games[0.0])
    bending = [g.wave_activity for g in games[0.2]]
    assert min(bending) > 0.05
    assert np.mean([g.wave_activity for g in games[0.0]]) <= MARKEDLY_LESS * np.mean(bending)
