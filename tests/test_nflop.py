"""The n-flop bars of SPEC §3: one winner, uniform winners, bias, cycling with no input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chisquare

from anc_cli.brain.nflop import NFlop, NFlopConfig, run_cycles


@pytest.mark.parametrize("n", [5, 3])
def test_ten_thousand_unbiased_cycles_have_one_uniform_winner(n):
    cfg = NFlopConfig(n=n)
    winners, settled = run_cycles(cfg, cycles=100, rng=np.random.default_rng(n), flops=100)
    assert winners.size == 10_000
    assert settled.mean() >= 0.999
    counts = np.bincount(winners.ravel(), minlength=n)
    assert chisquare(counts).pvalue > 0.01


@pytest.mark.parametrize("n", [5, 3])
def test_a_bias_raises_its_neurons_win_rate_monotonically(n):
    cfg = NFlopConfig(n=n)
    levels = [0.0, 0.01, 0.02, 0.04, 0.08]
    rates = []
    for level in levels:
        drive = np.zeros(n)
        drive[1] = level
        winners, settled = run_cycles(cfg, cycles=2, rng=np.random.default_rng(7), flops=3000,
                                      drive=drive)
        assert settled.mean() >= 0.999
        rates.append(np.mean(winners == 1))
    assert rates[0] == pytest.approx(1 / n, abs=0.03)
    assert all(later > earlier + 0.02 for earlier, later in zip(rates, rates[1:], strict=False))


def test_it_keeps_cycling_with_zero_input():
    cfg = NFlopConfig(n=5)
    flop, rng = NFlop(cfg), np.random.default_rng(3)
    states, high_phase_min = [], []
    for tick in range(200 * cfg.period):
        step = flop.step(0.0, rng)
        if tick % cfg.period == cfg.high_ticks - 1:
            high_phase_min.append(step.outputs.min())  # the high-energy state: all near 1
        if step.cycle_end:
            assert step.settled
            states.append(step.state)
        assert step.activity == pytest.approx(step.outputs.sum())
    assert len(states) == 200
    assert min(high_phase_min) > 0.9
    assert set(states) == set(range(5))
    changes = np.mean(np.diff(states) != 0)
    assert changes == pytest.approx(0.8, abs=0.1)  # a fresh winner each cycle, not a stuck one


def test_the_state_is_latched_for_a_whole_cycle():
    cfg = NFlopConfig(n=3)
    flop, rng = NFlop(cfg), np.random.default_rng(0)
    ticks = [flop.step(0.0, rng) for _ in range(3 * cfg.period)]
    assert all(t.state == -1 for t in ticks[:cfg.period - 1])
    for cycle in range(1, 3):
        block = ticks[cycle * cfg.period - 1:(cycle + 1) * cfg.period - 1]
        assert len({t.state for t in block}) == 1
        assert block[0].cycle_end and not any(t.cycle_end for t in block[1:])
    assert [t.k for t in ticks[:cfg.period]] == [3.0] * cfg.high_ticks + \
        [cfg.k_low] * (cfg.period - cfg.high_ticks)


def test_the_object_and_the_batch_run_the_same_dynamics():
    cfg = NFlopConfig(n=4)
    flop, rng = NFlop(cfg), np.random.default_rng(9)
    states = []
    for _ in range(20 * cfg.period):
        step = flop.step(0.0, rng)
        if step.cycle_end:
            states.append(step.state)
    winners, _ = run_cycles(cfg, cycles=20, rng=np.random.default_rng(9), flops=1)
    assert states == winners[:, 0].tolist()


def test_the_same_seed_gives_the_same_outputs():
    cfg = NFlopConfig()
    runs = []
    for _ in range(2):
        flop, rng = NFlop(cfg), np.random.default_rng(42)
        runs.append(np.array([flop.step(np.array([0.02, 0, 0.1, 0, 0]), rng).outputs
                              for _ in range(90)]))
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("bad", [{"n": 1}, {"k_low": 1.5}, {"k_low": 0.0},
                                 {"high_ticks": 30}, {"substeps": 0}])
def test_impossible_configs_are_refused(bad):
    with pytest.raises(ValueError):
        NFlopConfig(**bad)


def test_outside_neurons_drive_through_input_weights():
    """A 5-flop wired as SPEC §5's: neuron 1 on the constant-1 line, neuron 3 on presence p."""
    weights = np.zeros((2, 5))
    weights[0, 0], weights[1, 2] = 0.03, 0.2
    flop = NFlop(NFlopConfig(n=5), weights)
    assert np.allclose(flop.drive(np.array([1.0, 0.0])), [0.03, 0, 0, 0, 0])
    rng = np.random.default_rng(1)
    states = {"away": [], "touching": []}
    for presence, label in ((0.0, "away"), (1.0, "touching")):
        for _ in range(100 * flop.cfg.period):
            step = flop.step(np.array([1.0, presence]), rng)
            if step.cycle_end:
                states[label].append(step.state)
    away, touching = (np.bincount(states[k], minlength=5) / 100 for k in ("away", "touching"))
    assert away.argmax() == 0 and 0.4 < away[0] < 0.95  # the default state, but not always
    assert touching.argmax() == 2 and touching[2] > 0.9
    with pytest.raises(ValueError, match="shape"):
        NFlop(NFlopConfig(n=5), np.zeros((2, 4)))


@pytest.fixture(params=["C", "Python"])
def kernel(request, monkeypatch):
    """Each test of the running n-flop's tick runs with its tick in C (the build's) and in
    Python (a build without a C compiler)."""
    from anc_cli.brain import nflop

    if request.param == "Python":
        monkeypatch.setattr(nflop, "_compiled_substeps", None)
        monkeypatch.setattr(nflop, "_compiled_tick", None)
    return request.param


def test_the_c_substeps_are_built():
    """The package's build compiles them here (setup.py; a build without a compiler falls back
    to the Python loop, and this says so)."""
    from anc_cli.brain import nflop

    assert nflop.KERNEL == "C" and nflop._compiled_substeps is not None


def test_the_c_substeps_give_the_python_loops_bits():
    """The C substeps against the Python loop, compared with == on 20,000 random cases: 2 to
    9 neurons (and 600, more than its stack holds), 1 to 11 substeps, drives from calm to so
    large that exp overflows."""
    from anc_cli.brain import nflop

    draw = np.random.default_rng(5)
    for case in range(20000):
        n, substeps = int(draw.choice([2, 3, 5, 9])), int(draw.integers(1, 12))
        if case % 1000 == 0:
            n = 600
        values = draw.random(n).tolist()
        excitations = draw.normal(0.0, 10 ** draw.uniform(-2, 3), n).tolist()
        kicks = draw.normal(0.0, 0.3, n * substeps).tolist()
        rate, minus_gain = float(draw.random()), -float(draw.uniform(0.0, 100.0))
        loop = nflop._python_substeps(values, excitations, kicks, rate, minus_gain)
        assert nflop._compiled_substeps(values, excitations, kicks, rate, minus_gain) == loop, \
            case


def test_the_c_tick_gives_the_python_ticks_bits():
    """One driven tick in C (the drive, the excitations and the substeps) against the Python
    calls it replaces, compared with == on 5,000 random cases: 1 to 20 inputs into 2 to 9
    neurons, weights from calm to overflowing."""
    from anc_cli.brain import nflop

    draw = np.random.default_rng(6)
    for case in range(5000):
        n, m, substeps = int(draw.choice([2, 3, 5, 9])), int(draw.integers(1, 21)), 10
        cfg = NFlopConfig(n=n, substeps=substeps)
        values, k = draw.random(n).tolist(), float(draw.choice([cfg.k_top, cfg.k_low]))
        inputs = draw.normal(0.0, 1.0, m)
        weights = draw.normal(0.0, 10 ** draw.uniform(-2, 2.5), (m, n))
        kicks = draw.normal(0.0, cfg.kick_scale, n * substeps).tolist()
        drive = nflop.matmul(inputs, weights).tolist()
        loop = nflop.advance_scalar(cfg, values, k, drive, kicks)
        rate, minus_gain = 1.0 / (cfg.tau * cfg.substeps), -cfg.gain
        assert nflop._compiled_tick(values, k, inputs, weights, kicks, rate, minus_gain) == loop, \
            case


def test_the_c_tick_refuses_mismatched_inputs():
    from anc_cli.brain import nflop

    with pytest.raises(ValueError, match="weights"):
        nflop._compiled_tick([0.5] * 3, 3.0, np.ones(2), np.ones((3, 3)), [0.0] * 3, 0.1, -10.0)
    with pytest.raises(ValueError, match="kicks"):
        nflop._compiled_tick([0.5] * 3, 3.0, np.ones(2), np.ones((2, 3)), [0.0] * 4, 0.1, -10.0)
    with pytest.raises(ValueError, match="float64"):
        nflop._compiled_tick([0.5] * 3, 3.0, np.ones(2, dtype=np.float32), np.ones((2, 3)),
                             [0.0] * 3, 0.1, -10.0)


def test_the_c_substeps_refuse_mismatched_inputs():
    from anc_cli.brain import nflop

    with pytest.raises(ValueError, match="excitations"):
        nflop._compiled_substeps([0.5] * 3, [1.0] * 2, [0.0] * 3, 0.1, -10.0)
    with pytest.raises(ValueError, match="kicks"):
        nflop._compiled_substeps([0.5] * 3, [1.0] * 3, [0.0] * 4, 0.1, -10.0)
    with pytest.raises(TypeError):
        nflop._compiled_substeps([0.5] * 3, [1.0] * 3, ["a"] * 3, 0.1, -10.0)


@pytest.mark.parametrize("n", [5, 3])
def test_the_scalar_tick_gives_the_batched_ticks_bits(n, kernel):
    """advance_scalar (what a running n-flop does) against advance (numpy), compared with ==
    on 2,000 random states, drives, K values and noise streams, from calm to saturated."""
    from anc_cli.brain.nflop import advance, advance_scalar, tick_kicks

    cfg, draw = NFlopConfig(n=n), np.random.default_rng(11)
    for case in range(2000):
        outputs = draw.uniform(0.0, 1.0, n)
        drive = draw.normal(0.0, (0.01, 1.0, 30.0)[case % 3], n)
        k = float(draw.choice([cfg.k_top, cfg.k_low, draw.uniform(-5, 5)]))
        batched = advance(cfg, outputs, k, drive, np.random.default_rng(case))
        scalar = advance_scalar(cfg, outputs.tolist(), k, drive.tolist(),
                                tick_kicks(cfg, np.random.default_rng(case)))
        assert np.array(scalar).tobytes() == batched.tobytes(), case


def test_the_scalar_sigmoid_is_scipys_bit_for_bit():
    from scipy.special import expit

    from anc_cli.brain.nflop import expit_scalar

    x = np.concatenate([np.random.default_rng(2).normal(0.0, s, 20000) for s in (1, 10, 300)])
    assert np.array([expit_scalar(v) for v in x.tolist()]).tobytes() == expit(x).tobytes()
    assert expit_scalar(-800.0) == expit(-800.0) == 0.0 and expit_scalar(800.0) == 1.0


def test_a_saturated_net_input_gives_scipys_zero(kernel):
    """A drive so negative that exp overflows in the scalar sigmoid: the same bits as numpy."""
    from anc_cli.brain.nflop import advance, advance_scalar, tick_kicks

    cfg = NFlopConfig(n=3)
    drive = np.array([-200.0, 0.1, 0.0])
    batched = advance(cfg, np.full(3, 0.5), cfg.k_low, drive, np.random.default_rng(1))
    scalar = advance_scalar(cfg, [0.5] * 3, cfg.k_low, drive.tolist(),
                            tick_kicks(cfg, np.random.default_rng(1)))
    assert np.array(scalar).tobytes() == batched.tobytes() and scalar[0] < 0.5


def test_a_noise_stream_serves_the_numbers_a_draw_a_tick_gives():
    """Kicks fetched in blocks (across block edges, requests of 50 and 30 in turn, one larger
    than a block) against a Generator asked tick by tick, compared with ==; and a stream of
    another scale is refused."""
    from anc_cli.brain.nflop import NoiseStream, tick_kicks

    five, three = NFlopConfig(n=5), NFlopConfig(n=3, period=12, high_ticks=4)
    one_by_one, stream = np.random.default_rng(5), NoiseStream(np.random.default_rng(5),
                                                                five.kick_scale, block=70)
    for tick in range(400):
        for cfg in (five, three):
            assert tick_kicks(cfg, stream) == tick_kicks(cfg, one_by_one), tick
    big = stream.take(1000)
    assert big == one_by_one.normal(0.0, five.kick_scale, size=1000).tolist()
    with pytest.raises(ValueError, match="scale"):
        tick_kicks(NFlopConfig(n=5, noise_std=0.1), stream)


def test_a_running_nflop_ticks_the_same_with_a_generator_or_a_stream():
    from anc_cli.brain.nflop import NoiseStream

    cfg, weights = NFlopConfig(n=5), np.random.default_rng(4).normal(0.0, 1.0, (2, 5))
    by_generator, by_stream = NFlop(cfg, weights), NFlop(cfg, weights)
    rng, stream = np.random.default_rng(9), NoiseStream(np.random.default_rng(9),
                                                         cfg.kick_scale, block=128)
    for tick in range(300):
        inputs = np.array([1.0, tick % 7 / 7.0])
        by_generator.advance(inputs, rng)
        by_stream.advance(inputs, stream)
        assert by_generator.values == by_stream.values and by_generator.state == by_stream.state
