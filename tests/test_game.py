"""The game is solvable, and the two kinds of trace ask different things of the robot."""

from __future__ import annotations

from pathlib import Path

import pytest

from anc_cli.config import WorldConfig
from anc_cli.sim import game
from anc_cli.sim.baselines import make_baseline
from anc_cli.sim.bots import record_bot
from anc_cli.sim.episode import play_trace
from anc_cli.stages.replay import TrajectoryRecorder
from anc_cli.store.trace import read_trace

TRACES = Path(__file__).resolve().parents[1] / "traces"
CFG = WorldConfig()


def outcomes(trace):
    return {name: play_trace(trace, make_baseline(name, trace.world))
            for name in ("straight", "wave")}


def check_low(trace):
    result = outcomes(trace)
    assert result["wave"].won, result["wave"]
    assert result["straight"].outcome is None  # held, neither lifted out nor dropped
    assert result["straight"].rise < 0.05
    assert result["straight"].max_height - result["straight"].release_height < 0.05


def check_high(trace):
    assert outcomes(trace)["straight"].won


def test_shipped_low_trace_needs_the_robot():
    check_low(read_trace(TRACES / "low.h5"))


def test_shipped_high_trace_needs_only_an_upright_robot():
    check_high(read_trace(TRACES / "high.h5"))


def test_shipped_traces_are_20_s_bot_traces_in_the_default_world():
    for name in ("low", "high"):
        trace = read_trace(TRACES / f"{name}.h5")
        assert trace.producer == f"bot:{name}"
        assert trace.seconds == pytest.approx(20.0)
        assert trace.world == CFG
        assert trace.release_tick is not None


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_bot_traces_of_other_seeds_behave_alike(seed):
    low, _ = record_bot("low", CFG, seed, 30)
    high, _ = record_bot("high", CFG, seed, 30)
    check_low(low)
    check_high(high)


def test_bots_play_from_what_they_see():
    """Different seeds give different keys and release ticks; the low bot is passive later."""
    first, _ = record_bot("low", CFG, 10, 10)
    second, _ = record_bot("low", CFG, 11, 10)
    assert first.release_tick != second.release_tick or first.ball_start != second.ball_start
    assert not first.move[first.release_tick:].any() and not first.bend.any()
    high, _ = record_bot("high", CFG, 10, 10)
    assert high.bend[high.release_tick + 1:].all()


def test_a_won_ball_is_above_the_gaps_exit_by_at_most_a_tick_of_flight():
    """The straight robot wins the busy trace: judged once a tick, its ball's centre is then
    above the exit (its top plus the radius) by at most one tick of flight. A held ball never
    reaches the exit."""
    trace = read_trace(TRACES / "high.h5")
    recorder = TrajectoryRecorder()
    won = play_trace(trace, make_baseline("straight", trace.world), recorder)
    cfg, exit_at = trace.world, game.exit_height(trace.world)
    assert won.won and exit_at == pytest.approx(1.7)
    climb = recorder.arrays()["ball/velocity"][-1][1] * cfg.control_dt
    assert -1e-3 < won.final_height - exit_at <= climb
    held = play_trace(read_trace(TRACES / "low.h5"), make_baseline("straight", cfg))
    assert held.outcome is None and held.max_height < exit_at
