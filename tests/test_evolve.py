"""The hill climber and ``anc evolve``: indexed randomness, workers, resume, replay, bad input."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from anc_cli.brain.genome import GeneLayout
from anc_cli.cli import app
from anc_cli.config import WorldConfig
from anc_cli.evolve.climber import (
    Candidate,
    ClimbState,
    HillClimber,
    chromosome_at,
    generation_bar,
    grown,
    mutation,
    noise_index,
)
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.fitness import (
    Evaluation,
    bend_allowed,
    bending_saved,
    evaluate,
    evaluate_fresh,
    played_after_release,
)
from anc_cli.evolve.stop import StopRule
from anc_cli.seeding import run_stream
from anc_cli.sim.game import EpisodeResult
from anc_cli.stages.replay import evolved_robot, replay_evolved
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import read_artefact, write_artefact
from anc_cli.store.trace import read_trace, write_trace

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"


def evolve_args(trace: Path, out: Path, *extra: str) -> list[str]:
    return ["evolve", "--trace", str(trace), "--weights-dir", str(GOLDEN), "--out", str(out),
            "--quiet", "--json", *extra]


def datasets(path: Path) -> dict[str, np.ndarray]:
    return read_artefact(path).datasets


def same_run(a: Path, b: Path) -> bool:
    first, second = datasets(a), datasets(b)
    return sorted(first) == sorted(second) and all(
        np.array_equal(first[k], second[k]) for k in first)


# ------------------------------------------------------------------ the algorithm
def test_a_mutation_is_sparse_small_and_fixed_by_its_index():
    cfg = EvolveConfig()
    widths = cfg.widths(GeneLayout.for_robot())
    changes = np.array([mutation(widths, cfg, seed=3, index=i) for i in range(1, 401)])
    assert np.mean(changes != 0) == pytest.approx(0.10, abs=0.01)
    w3, wave = np.abs(changes[:, :48]), np.abs(changes[:, 48:])
    assert wave.max() <= cfg.mutation_size < w3.max() <= cfg.w3_mutation_size
    assert w3[w3 > 0].mean() == pytest.approx(cfg.w3_mutation_size / 2, rel=0.1)
    assert np.array_equal(mutation(widths, cfg, 3, 7), mutation(widths, cfg, 3, 7))
    assert not np.array_equal(mutation(widths, cfg, 3, 7), mutation(widths, cfg, 4, 7))
    with pytest.raises(ValueError, match="mutation sizes"):
        EvolveConfig(w3_mutation_size=0.0)


def test_one_mutation_size_for_all_genes_draws_what_a_scalar_size_draws():
    """Per-gene widths change nothing when they are all equal: runs made before them replay."""
    cfg = EvolveConfig(w3_mutation_size=0.1)
    widths = cfg.widths(GeneLayout.for_robot())
    assert np.all(widths == 0.1)
    rng = run_stream(3, "mutation", 7)
    changed = rng.random(192) < cfg.mutation_rate
    scalar = np.where(changed, rng.uniform(-0.1, 0.1, 192), 0.0)
    assert np.array_equal(mutation(widths, cfg, 3, 7), scalar)


def make_climber(cfg: EvolveConfig, state: ClimbState, seed: int = 0) -> HillClimber:
    return HillClimber(cfg, state, seed, np.full(state.parent.size, cfg.mutation_size))


def result(index: int, rise: float, saved: float = 0.0, outcome: str | None = None,
           wave: float = 0.0) -> Evaluation:
    """An evaluation that rose ``rise`` m, bent ``wave`` on average and did not spend
    ``saved`` bend-seconds."""
    return Evaluation(index, max(rise, 0.0), outcome, 5, rise, wave_activity=wave,
                      bending_saved_s=saved)


@pytest.mark.parametrize("selection", ["rise", "fitness"])
def test_tell_keeps_a_mutant_at_least_as_good_and_the_first_best_of_a_generation(selection):
    cfg = EvolveConfig(children=3, selection=selection, compare="stored")
    state = ClimbState.start(np.zeros(4), result(0, 0.2), cfg)
    climber = make_climber(cfg, state)
    batch = climber.ask()
    assert [c.index for c in batch] == [1, 2, 3]
    assert not climber.tell(batch, [result(c.index, 0.1) for c in batch])
    batch = climber.ask()
    assert [c.index for c in batch] == [4, 5, 6]
    rises = [0.2, 0.3, 0.3]
    assert climber.tell(batch, [result(c.index, r) for c, r in zip(batch, rises, strict=True)])
    assert state.parent_index == 5 and state.parent_fitness == 0.3 and state.accepted == 1
    assert np.array_equal(state.parent, batch[1].genes)
    assert state.history_evaluation == [0, 5] and state.evaluations == 6


def test_selection_on_the_rise_prefers_a_held_ball_to_a_dropped_one():
    """Both score 0 as SPEC fitness; by the rise the sinking ball beats the dropped one."""
    for selection, kept in (("rise", False), ("fitness", True)):
        cfg = EvolveConfig(selection=selection, compare="stored")
        state = ClimbState.start(np.zeros(4), result(0, -0.02), cfg)
        climber = make_climber(cfg, state)
        batch = climber.ask()
        assert climber.tell(batch, [result(1, -0.8)]) is kept
    with pytest.raises(ValueError, match="selection"):
        EvolveConfig(selection="luck")


def test_the_parent_is_replayed_and_mutants_must_reach_its_mean():
    """A lucky parent cannot block its mutants: each generation replays it beside them, and
    they compete with the mean of all its replays."""
    cfg = EvolveConfig(children=2, compare="mean")
    state = ClimbState.start(np.zeros(4), result(0, 0.70), cfg)  # a lucky first score
    climber = make_climber(cfg, state)
    batch = climber.ask()
    assert [(c.index, c.noise, c.parent) for c in batch] == [(1, 1, False), (2, 1, False),
                                                             (1, 1, True)]
    assert np.array_equal(batch[-1].genes, state.parent)
    # replayed, the parent only holds the ball: its mean falls to 0.35
    assert not climber.tell(batch, [result(1, -0.8), result(2, 0.3), result(1, 0.0)])
    assert state.parent_score == pytest.approx(0.35) and state.parent_samples == 2
    batch = climber.ask()
    assert [(c.index, c.noise) for c in batch] == [(3, 3), (4, 3), (3, 3)]
    assert climber.tell(batch, [result(3, 0.1), result(4, 0.25), result(3, 0.0)])  # mean 0.23
    assert state.parent_index == 4 and state.evaluations == 4 and state.accepted == 1
    assert state.parent_score == pytest.approx(0.25) and state.parent_samples == 1
    assert [noise_index(i, cfg) for i in range(6)] == [0, 1, 1, 3, 3, 5]
    with pytest.raises(ValueError, match="compare"):
        EvolveConfig(compare="never")


def test_a_replayed_parent_at_the_most_is_kept_until_its_replays_confirm_or_lower_it():
    """until_unbeatable with the parent replayed: a mutant can only tie a parent at the most
    any chromosome scores, so it does not replace it (a tie kept would start the parent's mean
    again from one draw, and no run would ever confirm one); the run ends once 3 replays
    average the most. A replay that scores less lowers the mean, and a tie is kept again."""
    cfg = EvolveConfig(compare="mean")
    most = 0.9
    state = ClimbState.start(np.zeros(4), result(0, most), cfg)
    climber = HillClimber(cfg, state, 0, np.full(4, cfg.mutation_size), most=most)
    stop = StopRule(until_unbeatable=True, most=most)
    assert not stop.reasons(state, 0.0, replays_parent=True)  # one draw: not yet
    assert not climber.tell(climber.ask(), [result(1, most), result(1, most)])
    assert state.parent_index == 0 and state.parent_samples == 2
    assert not stop.reasons(state, 0.0, replays_parent=True)
    assert not climber.tell(climber.ask(), [result(2, most), result(2, most)])
    assert state.parent_index == 0 and state.parent_samples == 3
    assert stop.reasons(state, 0.0, replays_parent=True) == [
        "score 0.90000 over 3 replays is the most any chromosome can score"]
    # a replay below the most brings the mean down: the tie beside it replaces the parent
    assert climber.tell(climber.ask(), [result(3, most), result(3, 0.5)])
    assert state.parent_index == 3 and state.parent_samples == 1
    # without the bound (no until_unbeatable) a tie replaces a parent at the most, as always
    state = ClimbState.start(np.zeros(4), result(0, most), cfg)
    unbounded = make_climber(cfg, state)
    assert unbounded.tell(unbounded.ask(), [result(1, most), result(1, most)])
    assert state.parent_index == 1 and state.parent_samples == 1


def test_a_mean_of_replays_at_the_most_is_at_it_to_a_nanometre():
    """The running mean of equal scores can miss them by an ulp (0.1 three times averages
    0.10000000000000002): with the parent replayed the stop rule allows AT_MOST_M for it; a
    stored score must reach the most to the bit."""
    assert (2 * 0.1 + 0.1) / 3 != 0.1
    state = ClimbState(np.zeros(2), 0.1, 0, parent_score=0.1 - 1e-12, parent_samples=3)
    assert StopRule(until_unbeatable=True, most=0.1).reasons(state, 0.0, replays_parent=True)
    assert not StopRule(until_unbeatable=True, most=0.1).reasons(state, 0.0)
    state.parent_score = 0.1 - 1e-8
    assert not StopRule(until_unbeatable=True, most=0.1).reasons(state, 0.0,
                                                                  replays_parent=True)


def test_paired_mutants_face_the_parents_replay_on_their_own_draw():
    """--compare paired: the parent is replayed as with mean, on the generation's noise, but
    its mutants face that replay, not the mean. A draw that drops the parent's ball then
    lowers its own generation's bar only: under mean it lowers the mean for the generations
    after it too, and a mutant the replay beats by 40 cm is kept (docs/sweeps.md, 'Why the
    busy human's robot does not stand still for every seed'). The mean of the replays is
    the parent's score under both."""
    games = [[result(1, 0.70), result(1, 0.90)],  # the replay lifts, the mutant less
             [result(2, -0.85), result(2, -0.80)],  # both drop the ball
             [result(3, 0.50), result(3, 0.90)]]  # the replay lifts, the mutant less
    for compare, kept, means in (("paired", [False, False, False], [0.85, 0.30, 0.45]),
                                 ("mean", [False, False, True], [0.85, 0.30, 0.50])):
        cfg = EvolveConfig(children=1, compare=compare)
        state = ClimbState.start(np.zeros(4), result(0, 0.80), cfg)
        climber = make_climber(cfg, state)
        batch = climber.ask()
        assert [(c.index, c.noise, c.parent) for c in batch] == [(1, 1, False), (1, 1, True)]
        told, scores = [], []
        for generation in games:
            told.append(climber.tell(climber.ask(), generation))
            scores.append(state.parent_score)
        assert told == kept and scores == pytest.approx(means), compare
    cfg = EvolveConfig(compare="paired")
    assert generation_bar(0.5, [result(1, 0.2)], cfg) == 0.2
    assert generation_bar(0.5, [result(1, 0.2)], EvolveConfig(compare="mean")) == 0.5
    with pytest.raises(ValueError, match="replays its parent once"):
        generation_bar(0.5, [result(1, 0.1), result(1, 0.2)], cfg)


def test_heights_are_compared_to_the_resolution():
    """A held ball a few micrometres lower (another noise draw) is as good as its parent."""
    cfg = EvolveConfig(resolution=0.01, compare="stored")
    state = ClimbState.start(np.zeros(4), result(0, 0.000031), cfg)
    climber = make_climber(cfg, state)
    assert climber.tell(climber.ask(), [result(1, -0.000012)])  # same centimetre: neutral
    assert not climber.tell(climber.ask(), [result(2, -0.012)])  # a centimetre lower
    assert climber.tell(climber.ask(), [result(3, 0.013)]) and state.parent_score == 0.01
    exact = EvolveConfig(resolution=0.0)
    assert result(0, 0.000031).score(exact) > result(1, -0.000012).score(exact)
    with pytest.raises(ValueError, match="resolution"):
        EvolveConfig(resolution=-1.0)


def test_the_effort_cost_makes_a_straighter_winner_of_equal_rise_the_better_one():
    """A won game gains cost x the bend-seconds it saved: a winner that lifts as high but
    saves more replaces its parent, one that saves less does not, and one that lifts a
    centimetre higher for a little less saving still does."""
    cfg = EvolveConfig(resolution=0.01, compare="stored", effort_cost=0.02)
    assert won(0, 0.70, 2.5).score(cfg) == pytest.approx(0.75)
    assert won(0, 0.70, 2.5).score(EvolveConfig(resolution=0.01)) == pytest.approx(0.70)
    state = ClimbState.start(np.zeros(4), won(0, 0.70, 2.5, wave=0.25), cfg)
    climber = make_climber(cfg, state)
    assert not climber.tell(climber.ask(), [won(1, 0.70, 2.0, wave=0.28)])  # saves less
    assert climber.tell(climber.ask(), [won(2, 0.70, 4.0, wave=0.10)])  # saves more: 0.78
    assert not climber.tell(climber.ask(), [won(3, 0.73, 2.0, wave=0.28)])  # 0.77 < 0.78
    assert climber.tell(climber.ask(), [won(4, 0.76, 2.0, wave=0.30)])  # 0.80
    assert state.history_wave_activity == pytest.approx([0.25, 0.10, 0.30])
    assert state.history_fitness == [0.70, 0.70, 0.76]
    with pytest.raises(ValueError, match="effort_cost"):
        EvolveConfig(effort_cost=-0.1)


def test_bending_costs_nothing_until_the_ball_is_out():
    """A held or dropped ball scores its rise alone, however much the robot bent, so the
    search for the lift is not taxed; a win never scores below its own rise."""
    cfg = EvolveConfig(effort_cost=0.02)
    assert result(0, 0.40, 3.0).score(cfg) == result(0, 0.40, 0.0).score(cfg) == 0.40
    assert result(0, -0.8, 3.0, "lost").score(cfg) == -0.8
    assert won(0, 0.70, 0.0).score(cfg) == 0.70 < won(0, 0.70, 0.1).score(cfg)


def test_a_game_saves_the_bending_it_did_not_spend_and_the_time_it_did_not_take():
    """The most a trace allows is 0.5 over its time after the release; a game spends its
    mean |u - 0.5| over its own time after the release, so a quicker win saves more."""
    trace = read_trace(ROOT / "traces" / "low.h5")
    dt, after = trace.world.control_dt, trace.ticks - trace.release_tick
    game = EpisodeResult(outcome="won", ticks=trace.release_tick + 300,
                         release_tick=trace.release_tick, release_height=0.9,
                         final_height=1.7, max_height=1.7, wave_activity=0.25)
    assert bending_saved(trace, game) == pytest.approx(0.5 * after * dt - 0.25 * 300 * dt)
    slower = dataclasses.replace(game, ticks=trace.release_tick + 600)
    assert bending_saved(trace, slower) < bending_saved(trace, game)
    unreleased = dataclasses.replace(game, release_tick=None)
    assert bending_saved(trace, unreleased) == 0.0


def test_at_its_rate_a_win_saves_by_bending_less_each_second_not_by_ending_sooner():
    """--effort-basis rate: the saving is what a game's mean |u - 0.5| leaves of the most over
    all the trace's time after the release. Two wins that bend alike each second save alike
    however soon they end (spent: the sooner saves more), and a still robot that waits for its
    partner's lift saves more than one that lifts the ball out fast while waving (spent: the
    fast one can save as much)."""
    trace = read_trace(ROOT / "traces" / "high.h5")
    release, dt = trace.release_tick, trace.world.control_dt

    def win(ticks_after_release: int, wave: float) -> Evaluation:
        game = EpisodeResult(outcome="won", ticks=release + ticks_after_release,
                             release_tick=release, release_height=0.9, final_height=1.7,
                             max_height=1.7, wave_activity=wave)
        return dataclasses.replace(won(0, 0.8, bending_saved(trace, game), wave),
                                   bend_allowed_s=bend_allowed(trace, game.release_tick))

    spent = EvolveConfig(effort_cost=0.02)
    rate = dataclasses.replace(spent, effort_basis="rate")
    fast, slow = win(150, 0.25), win(600, 0.25)
    assert fast.score(spent) > slow.score(spent)
    assert fast.score(rate) == slow.score(rate)
    assert fast.effort_saved_s(rate) == pytest.approx(
        0.5 * (trace.ticks - release) * dt * (1 - 0.25 / 0.5))
    still = win(trace.ticks - release - 1, 0.01)  # waits all but the trace's last tick
    waving = win(int(0.01 / 0.25 * (trace.ticks - release)), 0.25)  # bends as much, sooner
    assert waving.score(spent) == pytest.approx(still.score(spent), abs=0.001)
    assert still.score(rate) - waving.score(rate) == pytest.approx(
        0.02 * 0.5 * (trace.ticks - release) * dt * (0.25 - 0.01) / 0.5)
    standing = win(300, 0.0)  # bends nothing: both bases save all the trace allows
    assert standing.score(rate) == standing.score(spent)
    with pytest.raises(ValueError, match="effort_basis"):
        EvolveConfig(effort_basis="time")


def test_a_clock_prices_a_wins_time_so_at_its_rate_the_sooner_of_two_wins_ranks_first():
    """--effort-clock K: a win also spends K bend-seconds a second from the release to its
    end. At its rate two wins that bend alike then rank by how soon they end, by exactly K
    times the seconds between them, and a slow win that bends a little less (luck, under
    the stored score) no longer outranks a sure fast one; a still robot that waits for its
    partner still outranks one that waves the ball out sooner while the clock costs less than
    the wave. Games not won gain nothing, so the clock does not touch them."""
    trace = read_trace(ROOT / "traces" / "high.h5")
    release, dt = trace.release_tick, trace.world.control_dt
    after = (trace.ticks - release) * dt  # the trace's time after the release, s

    def win(ticks_after_release: int, wave: float) -> Evaluation:
        game = EpisodeResult(outcome="won", ticks=release + ticks_after_release,
                             release_tick=release, release_height=0.9, final_height=1.7,
                             max_height=1.7, wave_activity=wave)
        return dataclasses.replace(won(0, 0.8, bending_saved(trace, game), wave),
                                   bend_allowed_s=bend_allowed(trace, game.release_tick),
                                   played_s=played_after_release(trace, game))

    rate = EvolveConfig(effort_cost=0.02, effort_basis="rate")
    clock = dataclasses.replace(rate, effort_clock=0.3)
    fast, slow = win(150, 0.25), win(600, 0.25)
    assert fast.score(rate) == slow.score(rate)
    assert fast.score(clock) - slow.score(clock) == pytest.approx(0.02 * 0.3 * 450 * dt)
    sure, lucky = win(245, 0.239), win(586, 0.197)  # seed 1's two low winners (docs/sweeps.md)
    assert lucky.score(rate) > sure.score(rate) and sure.score(clock) > lucky.score(clock)
    still, waving = win(592, 0.0), win(157, 0.268)  # the busy human's lift; a fast wave
    assert still.score(clock) > waving.score(clock)
    assert still.effort_saved_s(clock) == pytest.approx(0.5 * after - 0.3 * 592 * dt)
    lost = result(1, 0.5)
    assert lost.score(clock) == lost.score(rate) == 0.5
    spent_clock = dataclasses.replace(clock, effort_basis="spent")  # beside spent alike
    unpriced = dataclasses.replace(spent_clock, effort_clock=0.0)
    assert fast.score(spent_clock) - fast.score(unpriced) == pytest.approx(-0.02 * 0.3 * 150 * dt)
    with pytest.raises(ValueError, match="effort_clock"):
        EvolveConfig(effort_clock=-0.1)


def test_a_win_can_be_scored_at_the_gaps_exit():
    """With win_height="exit", every win scores the exit's rise (the ball's centre is a tick
    of flight above it, more for a flick), so no game in play can outscore a win, however
    much it bent; other games keep their rise."""
    flick = dataclasses.replace(won(1, 0.80, 1.0), exit_rise=0.76)
    upright = dataclasses.replace(won(2, 0.77, 2.5), exit_rise=0.76)
    assert flick.score(EvolveConfig()) > upright.score(EvolveConfig())  # SPEC: the centre
    exit = EvolveConfig(win_height="exit", effort_cost=0.02)
    assert flick.score(exit) == pytest.approx(0.78) and upright.score(exit) == 0.81
    near_the_top = dataclasses.replace(result(3, 0.759), exit_rise=0.76)
    bent_winner = dataclasses.replace(won(4, 0.77, 0.0), exit_rise=0.76)
    assert near_the_top.score(exit) == 0.759 < bent_winner.score(exit) == 0.76
    with pytest.raises(ValueError, match="win_height"):
        EvolveConfig(win_height="top")


def won(index: int, rise: float, saved: float, wave: float = 0.0) -> Evaluation:
    return result(index, rise, saved, "won", wave)


def test_the_history_rebuilds_every_accepted_chromosome_exactly():
    cfg = EvolveConfig(compare="mean")
    initial = np.random.default_rng(0).normal(size=192)
    state = ClimbState.start(initial, result(0, 0.0), cfg)
    climber = make_climber(cfg, state, seed=9)
    rng = np.random.default_rng(1)
    for _ in range(30):
        batch: list[Candidate] = climber.ask()
        rise = -(0.0 if rng.uniform() < 0.4 else 1.0)  # ties with the replayed parent: kept
        climber.tell(batch, [result(batch[0].index, rise), result(batch[0].index, 0.0)])
    assert state.accepted > 3
    rebuilt = chromosome_at(initial, state.history_evaluation[1:], cfg, 9, np.full(192, 0.1))
    assert np.array_equal(rebuilt, state.parent)


def test_the_touch_step_widens_while_the_climber_stalls_and_is_back_once_the_score_rises():
    """--touch-patience: after every 4 mutants without a better score the touch gene's step
    grows by its size (capped), an accepted tie does not end the stall, a rise does; every
    other gene keeps its step and the draws are the base step's, scaled. The history rebuilds
    exactly, from its scores."""
    layout = GeneLayout.for_robot(initiator_gene=True, touch_gene=True)
    cfg = EvolveConfig(touch_patience=4)
    widths, grows = cfg.widths(layout), cfg.grows(layout)
    touch = layout.names().index("flop5_touch[0,0]")
    assert np.flatnonzero(grows).tolist() == [touch]
    assert not EvolveConfig().grows(layout).any()
    wide = grown(widths, grows, cfg, 9)
    assert wide[touch] == pytest.approx(3 * 0.1) and np.array_equal(np.delete(wide, touch),
                                                                     np.delete(widths, touch))
    assert grown(widths, grows, cfg, 1000)[touch] == pytest.approx(8 * 0.1)  # the cap
    base, scaled = mutation(widths, cfg, 3, 5), mutation(wide, cfg, 3, 5)
    assert np.array_equal(np.delete(base, touch), np.delete(scaled, touch))
    assert scaled[touch] == pytest.approx(3 * base[touch])
    initial = np.random.default_rng(0).normal(size=layout.size)
    state = ClimbState.start(initial, result(0, 0.0), cfg)
    climber = HillClimber(cfg, state, 4, widths, grows)  # seed 4 moves the touch gene in
    # mutants 10 and 17, at 3 and 5 times its step
    # rises: a tie at mutant 10 (kept, still stalled), a better score at 17 (the stall ends)
    rises = {10: 0.0, 17: 0.5}
    stalled = [*range(16), 16, 0, 1, 2, 3, 4, 5, 6]  # mutants 1..24: since the last rise
    widest = 0.0
    for i in range(1, 25):
        (candidate,) = climber.ask()
        step = grown(widths, grows, cfg, stalled[i - 1])
        assert np.array_equal(candidate.genes, state.parent + mutation(step, cfg, 4, i)), i
        widest = max(widest, abs(mutation(step, cfg, 4, i)[touch]))
        climber.tell([candidate], [result(i, rises.get(i, -1.0))])
    assert state.history_evaluation == [0, 10, 17] and widest > cfg.touch_mutation_size
    rebuilt = chromosome_at(initial, state.history_evaluation[1:], cfg, 4, widths, grows,
                            state.history_score)
    assert np.array_equal(rebuilt, state.parent)
    fixed = chromosome_at(initial, state.history_evaluation[1:], cfg, 4, widths)
    assert fixed[touch] != state.parent[touch]  # the grown steps are in it
    with pytest.raises(ValueError, match="scores"):
        chromosome_at(initial, state.history_evaluation[1:], cfg, 4, widths, grows)
    with pytest.raises(ValueError, match="touch_patience"):
        EvolveConfig(touch_patience=-1)
    with pytest.raises(ValueError, match="cma"):
        EvolveConfig(strategy="cma", touch_patience=5)


def test_the_w3_step_widens_with_its_own_patience_beside_the_touch_gene():
    """--w3-patience: every W3 gene's step grows by its size after every that many mutants
    without a better score, the touch gene's by its own patience, the wave genes keep theirs;
    a climber with both rebuilds its history exactly from its scores."""
    layout = GeneLayout.for_robot(initiator_gene=True, touch_gene=True)
    cfg = EvolveConfig(w3_patience=3, touch_patience=5)
    widths, grows = cfg.widths(layout), cfg.grows(layout)
    w3 = np.array([name.startswith("w3[") for name in layout.names()])
    touch = layout.names().index("flop5_touch[0,0]")
    others = ~w3 & (np.arange(layout.size) != touch)
    assert set(grows[w3]) == {3} and grows[touch] == 5 and not grows[others].any()
    wide = grown(widths, grows, cfg, 7)  # 1 + 7 // 3 = 3 times W3's, 1 + 7 // 5 = 2 times
    assert np.allclose(wide[w3], 3 * 0.5) and wide[touch] == pytest.approx(2 * 0.1)
    assert np.array_equal(wide[others], widths[others])
    assert np.allclose(grown(widths, grows, cfg, 1000)[w3], 8 * 0.5)  # the cap
    assert cfg.widens and EvolveConfig(w3_patience=2).widens and not EvolveConfig().widens
    initial = np.random.default_rng(0).normal(size=layout.size)
    state = ClimbState.start(initial, result(0, 0.0), cfg)
    climber = HillClimber(cfg, state, 6, widths, grows)
    rng = np.random.default_rng(2)
    for i in range(1, 40):
        (candidate,) = climber.ask()
        climber.tell([candidate], [result(i, rng.choice([-1.0, 0.0, 0.01 * i], p=[.8, .1, .1]))])
    assert len(state.history_evaluation) > 3 and np.diff(state.history_evaluation).max() > 6
    rebuilt = chromosome_at(initial, state.history_evaluation[1:], cfg, 6, widths, grows,
                            state.history_score)
    assert np.array_equal(rebuilt, state.parent)
    assert not np.array_equal(chromosome_at(initial, state.history_evaluation[1:], cfg, 6,
                                            widths), state.parent)
    with pytest.raises(ValueError, match="w3_patience"):
        EvolveConfig(w3_patience=-1)
    with pytest.raises(ValueError, match="--w3-patience"):
        EvolveConfig(strategy="cma", w3_patience=5)


def test_an_effort_resolution_makes_wins_that_save_a_little_more_ties():
    """--effort-resolution: a won game's effort gain is compared to it, so a mutant that
    saves a tenth of a millimetre more ties its parent (and one saving a centimetre more
    still beats it); without it the gain is as it is. Games not won are as before."""
    fine, coarse = (EvolveConfig(win_height="exit", effort_cost=0.02, effort_resolution=r)
                    for r in (0.0, 0.01))
    parent, thrifty = won(0, 0.70, 2.500, wave=0.25), won(1, 0.70, 2.505, wave=0.24)
    assert thrifty.score(fine) > parent.score(fine)
    assert thrifty.score(coarse) == parent.score(coarse) == pytest.approx(0.75)
    assert won(2, 0.70, 3.0).score(coarse) == pytest.approx(0.76)
    assert result(3, 0.4321, 3.0).score(coarse) == 0.4321
    with pytest.raises(ValueError, match="effort_resolution"):
        EvolveConfig(effort_resolution=-0.01)


def test_stop_rules():
    state = ClimbState(np.zeros(2), 0.5, 0, evaluations=10, accepted=3)
    assert StopRule(accepted=3).reasons(state, 0.0)
    assert not StopRule(accepted=4, evaluations=11).reasons(state, 0.0)
    assert StopRule(minutes=1.0).reasons(state, 61.0)
    assert StopRule(target=0.5).reasons(state, 0.0)
    # with the parent replayed, one lucky win is not enough: 3 replays must average the target
    assert not StopRule(target=0.5).reasons(state, 0.0, replays_parent=True)
    state.parent_score, state.parent_samples = 0.6, 2
    assert not StopRule(target=0.5).reasons(state, 0.0, replays_parent=True)
    state.parent_samples = 3
    assert StopRule(target=0.5).reasons(state, 0.0, replays_parent=True)
    assert not StopRule().is_set() and StopRule(target=0.5).is_set()
    assert not StopRule().is_set()
    # the most any chromosome can score: met at it, not below it, and not a budget of its own
    state.parent_score = 0.9
    assert StopRule(until_unbeatable=True, most=0.9).reasons(state, 0.0)
    assert not StopRule(until_unbeatable=True, most=0.9000001).reasons(state, 0.0)
    assert not StopRule(most=0.9).reasons(state, 0.0)
    assert not StopRule(until_unbeatable=True, most=0.9).is_set()


# ------------------------------------------------------------------ the command
@pytest.mark.parametrize(("children", "compare"), [(1, "stored"), (3, "stored"), (1, "mean"),
                                                   (2, "mean"), (2, "paired")])
def test_worker_count_does_not_change_the_result(runner, short_trace, tmp_path, children,
                                                 compare):
    for workers in ("1", "2"):
        result = runner.invoke(app, evolve_args(short_trace, tmp_path / f"w{workers}.h5",
                                                "--evaluations", "12", "--seed", "5",
                                                "--children", str(children),
                                                "--compare", compare, "--resolution", "0.01",
                                                "--workers", workers))
        assert result.exit_code == 0, result.output
    assert same_run(tmp_path / "w1.h5", tmp_path / "w2.h5")
    summary = json.loads(result.stdout)
    assert summary["evaluations"] == 12 and summary["workers"] == 2
    assert summary["compare"] == compare
    assert read_evolution(tmp_path / "w1.h5").evolve.children == children


def legs_and_serial(runner, trace: Path, tmp_path: Path, options: list[str], first: int,
                    total: int) -> tuple[Path, Path, dict, dict]:
    """A run of ``total`` evaluations made twice: in two legs on two workers (``first``, then
    resumed) and in one leg on one worker; both files and the two commands' --json summaries
    (the first leg's, the serial run's)."""
    legs, serial = tmp_path / "legs.h5", tmp_path / "serial.h5"
    summaries = []
    for out, budget, more in ((legs, first, ["--workers", "2"]),
                              (legs, total, ["--workers", "2", "--resume"]),
                              (serial, total, ["--workers", "1"])):
        result = runner.invoke(app, evolve_args(trace, out, "--evaluations", str(budget),
                                                *options, *more))
        assert result.exit_code == 0, result.output
        summaries.append(json.loads(result.stdout))
    return legs, serial, summaries[0], summaries[2]


@pytest.mark.parametrize("children", [1, 2])
def test_a_run_resumed_on_two_workers_equals_one_serial_run(runner, short_trace, tmp_path,
                                                            children):
    """Two legs with a pool (the second resumes a parent that is no longer the initial one:
    the workers must not take its games for guesses made from an older parent) end where one
    leg with one worker does; the run must have accepted mutants in both legs."""
    legs, serial, first, _ = legs_and_serial(runner, short_trace, tmp_path,
                                             ["--seed", "0", "--children", str(children)], 6, 14)
    assert first["accepted"] >= 1
    assert same_run(legs, serial)
    history = read_evolution(serial).state.history_evaluation
    assert any(index > 6 for index in history), "the test needs an acceptance in the 2nd leg"


def test_a_mean_run_replays_to_its_stored_fitness(runner, short_trace, tmp_path):
    out = tmp_path / "m.h5"
    result = runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "10",
                                            "--compare", "mean", "--children", "2"))
    assert result.exit_code == 0, result.output
    for accepted in range(len(read_evolution(out).state.history_evaluation)):
        replayed = runner.invoke(app, ["replay", str(out), "--accepted", str(accepted),
                                       "--json", "-q"])
        summary = json.loads(replayed.stdout)
        assert summary["fitness"] == summary["stored_fitness"]


def test_an_impossible_climber_is_one_line(runner, short_trace, tmp_path):
    result = runner.invoke(app, evolve_args(short_trace, tmp_path / "x.h5", "--evaluations", "2",
                                            "--compare", "luck"))
    assert result.exit_code == 2 and "compare" in result.output
    assert not (tmp_path / "x.h5").exists()


def test_info_gives_the_evolution_summary(runner, short_trace, tmp_path):
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "6",
                                          "--workers", "1")).exit_code == 0
    info = json.loads(runner.invoke(app, ["info", str(out), "--json"]).stdout)
    for key in ("best_fitness", "evaluations", "accepted"):
        assert key in info["summary"]
    assert info["datasets"]["best"]["shape"] == [192]
    assert [ref["kind"] for ref in info["inputs"]] == ["trace"] + ["weights"] * 4
    assert all(ref["status"] == "ok" for ref in info["inputs"])


def test_replay_measures_exactly_the_stored_fitness(runner, short_trace, tmp_path):
    out = tmp_path / "e.h5"
    result = runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "16",
                                            "--workers", "1", "--seed", "2"))
    assert result.exit_code == 0, result.output
    record = read_evolution(out)
    chosen = [None] + sorted(np.random.default_rng(0).choice(
        len(record.state.history_fitness), size=min(3, len(record.state.history_fitness)),
        replace=False).tolist())
    for accepted in chosen:
        args = ["replay", str(out), "--json"] + ([] if accepted is None else
                                                 ["--accepted", str(accepted)])
        replayed = json.loads(runner.invoke(app, args).stdout)
        expected = (record.state.parent_fitness if accepted is None
                    else record.state.history_fitness[accepted])
        assert replayed["fitness"] == expected == replayed["stored_fitness"]


def test_fresh_noise_draws_are_their_own_and_reproducible(runner, short_trace, tmp_path):
    """--draws plays the best on noise no evaluation of the run used, the same every time."""
    out, trajectory = tmp_path / "e.h5", tmp_path / "t.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "3",
                                          "--workers", "1")).exit_code == 0
    args = ["replay", str(out), "--draws", "3", "--json", "--quiet"]
    first = json.loads(runner.invoke(app, [*args, "--out", str(trajectory)]).stdout)
    assert first["fresh_draws"] == 3 and 0 <= first["fresh_wins"] <= 3
    assert json.loads(runner.invoke(app, args).stdout) == first
    assert read_artefact(trajectory).summary["fresh_mean_rise_m"] == first["fresh_mean_rise_m"]
    chosen = evolved_robot(out)
    fresh = [evaluate_fresh(chosen.problem, chosen.genes, d) for d in range(3)]
    assert np.mean([r.rise for r in fresh]) == first["fresh_mean_rise_m"]
    assert np.mean([r.wave_activity for r in fresh]) == first["fresh_mean_wave_activity"]
    own = {evaluate(chosen.problem, chosen.genes, i).rise for i in range(4)}
    assert not own & {r.rise for r in fresh}  # other noise than evaluations 0 .. 3
    for bad in (["--baseline", "wave", "--trace", str(short_trace)], [str(out), "--no-ball"]):
        line = one_error_line(runner.invoke(app, ["replay", *bad, "--draws", "2"]))
        assert "--draws needs an evolution artefact" in line


def test_a_replay_is_recorded_with_the_controller_state(runner, short_trace, tmp_path):
    out, trajectory = tmp_path / "e.h5", tmp_path / "t.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "2",
                                          "--workers", "1")).exit_code == 0
    result = runner.invoke(app, ["replay", str(out), "--out", str(trajectory), "--quiet"])
    assert result.exit_code == 0, result.output
    data = datasets(trajectory)
    ticks = len(data["time"])
    assert data["controller/flop5"].shape == (ticks, 5)
    assert data["controller/behaviour"].shape == (ticks,)
    assert data["controller/activity/flop3"].shape == (ticks,)


def test_resume_after_sigkill_equals_an_uninterrupted_run(runner, short_trace, tmp_path):
    budget = ["--evaluations", "24", "--seed", "4", "--workers", "1"]
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, evolve_args(short_trace, whole, *budget)).exit_code == 0
    killed = tmp_path / "killed.h5"
    command = [sys.executable, "-m", "anc_cli", *evolve_args(short_trace, killed, *budget,
                                                             "--checkpoint-seconds", "0")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if killed.exists() and read_artefact(killed).meta["evaluations"] >= 6:
            break
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    partial = read_artefact(killed).meta
    assert not partial["done"] and partial["evaluations"] < 24
    resumed = runner.invoke(app, evolve_args(short_trace, killed, *budget, "--resume"))
    assert resumed.exit_code == 0, resumed.output
    assert same_run(whole, killed)
    assert read_artefact(killed).meta["done"]


def hears_ctrl_c() -> None:
    """(In a test's child, before it starts.) SIGINT to its default action, as a terminal's
    foreground job has it: a job a shell starts in the background (``cmd &``, as a CI runner
    may) starts with SIGINT ignored, and Python leaves an ignored SIGINT ignored, so the
    Ctrl-C sent to the child would go unheard and the run end normally."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting to be reaped)."""
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal: Linux")
def test_a_run_killed_with_sigkill_leaves_no_worker_behind(short_trace, tmp_path):
    command = [sys.executable, "-m", "anc_cli", *evolve_args(short_trace, tmp_path / "k.h5",
                                                             "--evaluations", "400",
                                                             "--workers", "2")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, workers = time.monotonic() + 60, set()
    while time.monotonic() < deadline and len(workers) < 2:
        workers = {pid for pid in _children(process.pid) if _alive(pid)}
        time.sleep(0.05)
    assert len(workers) == 2, "the run should have started its two workers"
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in workers)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process table: Linux /proc")
def test_ctrl_c_on_two_workers_exits_130_leaves_nothing_and_resumes_to_the_same_run(
        runner, short_trace, tmp_path):
    """Issue 20, item 3: SIGINT to ``anc evolve --workers 2`` mid-run exits 130 with its
    checkpoint written and no worker left; ``--resume`` on two workers then ends where one
    uninterrupted serial run ends, every dataset and count alike, with an acceptance after
    the interruption."""
    budget = ["--evaluations", "24", "--seed", "4", "--children", "2"]
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, evolve_args(short_trace, whole, *budget,
                                          "--workers", "1")).exit_code == 0
    stopped = tmp_path / "stopped.h5"
    command = [sys.executable, "-m", "anc_cli", *evolve_args(
        short_trace, stopped, *budget, "--workers", "2", "--checkpoint-seconds", "0")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               preexec_fn=hears_ctrl_c)
    deadline, workers = time.monotonic() + 120, set()
    while time.monotonic() < deadline:
        workers |= {pid for pid in _children(process.pid) if _alive(pid)}
        if stopped.exists() and read_artefact(stopped).meta["evaluations"] >= 6:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=60) == 130
    # the two pool workers at least (a fresh clone's CI once saw a third child, a pid next to
    # theirs, that did not show again in many runs): every child seen must be gone
    assert len(workers) >= 2 and not any(_alive(pid) for pid in workers)
    partial = read_artefact(stopped).meta
    assert not partial["done"] and 6 <= partial["evaluations"] < 24
    resumed = runner.invoke(app, evolve_args(short_trace, stopped, *budget, "--workers", "2",
                                             "--resume"))
    assert resumed.exit_code == 0, resumed.output
    assert same_run(whole, stopped)
    first, second = read_artefact(whole).meta, read_artefact(stopped).meta
    for key in ("evaluations", "accepted", "best_index", "best_score", "best_samples"):
        assert first[key] == second[key]
    assert second["accepted"] > partial["accepted"]  # an acceptance after the interruption


# ------------------------------------------------------------------ bad input
def one_error_line(result, code: int = 2) -> str:
    """The one ``anc: error:`` line of a command that exited with ``code``."""
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("anc: error: ")
    return lines[0]


def test_evolve_needs_a_budget(runner, short_trace, tmp_path):
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "e.h5")))
    assert "budget" in line


def test_weights_of_the_wrong_net(runner, short_trace, tmp_path):
    weights = tmp_path / "weights"
    shutil.copytree(GOLDEN, weights)
    shutil.copy(weights / "wave.h5", weights / "timing.h5")
    args = evolve_args(short_trace, tmp_path / "e.h5", "--evaluations", "2")
    args[args.index("--weights-dir") + 1] = str(weights)
    line = one_error_line(runner.invoke(app, args))
    assert "timing.h5" in line and "expected the 'timing' net" in line
    assert not (tmp_path / "e.h5").exists()


def test_a_trace_from_another_world(runner, tmp_path):
    trace = read_trace(ROOT / "traces" / "low.h5")
    other = dataclasses.replace(trace, world=WorldConfig(ball_radius=0.09))
    path = write_trace(tmp_path / "other.h5", other, seed=1)
    line = one_error_line(runner.invoke(app, evolve_args(path, tmp_path / "e.h5",
                                                         "--evaluations", "2")))
    assert "another world config" in line and "ball_radius" in line


def test_a_chromosome_of_the_wrong_length(runner, short_trace, tmp_path):
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "1",
                                          "--workers", "1")).exit_code == 0
    artefact = read_artefact(out)
    data = dict(artefact.datasets, best=artefact["best"][:100])
    write_artefact(out, "evolution", data, config=artefact.config, seed=artefact.seed,
                   inputs=artefact.inputs, meta=artefact.meta, summary=artefact.summary)
    line = one_error_line(runner.invoke(app, ["replay", str(out)]))
    assert "100 genes" in line and "192" in line


def test_resume_with_another_seed_is_refused_and_keeps_the_file(runner, short_trace, tmp_path):
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "2",
                                          "--workers", "1")).exit_code == 0
    before = out.read_bytes()
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "4",
                                                         "--seed", "9", "--resume")))
    assert "--seed 0" in line
    assert out.read_bytes() == before


def made_before(run: Path, setting: str) -> None:
    """Rewrite ``run`` as a run made before its climber had ``setting``: not in its config."""
    artefact = read_artefact(run)
    old = {k: v for k, v in artefact.config["evolve"].items() if k != setting}
    write_artefact(run, "evolution", artefact.datasets, config=dict(artefact.config, evolve=old),
                   seed=artefact.seed, inputs=artefact.inputs, meta=artefact.meta,
                   summary=artefact.summary)


def test_a_run_made_before_w3_had_its_own_mutation_size_rebuilds_its_history(
        runner, short_trace, tmp_path):
    """Such runs mutated W3 by ``mutation_size`` too; read back, they still do."""
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "6", "--workers",
                                          "1", "--w3-mutation-size", "0.1")).exit_code == 0
    made_before(out, "w3_mutation_size")
    record = read_evolution(out)
    assert record.evolve.w3_mutation_size == record.evolve.mutation_size == 0.1
    last = len(record.state.history_evaluation) - 1
    assert last >= 1
    rebuilt = chromosome_at(record.initial, record.state.history_evaluation[1:], record.evolve,
                            record.seed, record.evolve.widths(record.layout))
    assert np.array_equal(rebuilt, record.state.parent)


def test_a_run_made_before_the_effort_cost_reads_back_with_none(
        runner, short_trace, tmp_path):
    """No ``effort_cost`` or ``win_height`` in its config, no ``history/wave_activity``: it
    cost nothing, a win scored the ball's centre, and the wave activity of its accepted
    chromosomes is unknown (NaN)."""
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "4", "--workers",
                                          "1", "--effort-cost", "0.3", "--win-height",
                                          "exit")).exit_code == 0
    assert read_evolution(out).evolve.effort_cost == 0.3
    artefact = read_artefact(out)
    old = {k: v for k, v in artefact.config["evolve"].items()
           if k not in ("effort_cost", "win_height")}
    kept = {k: v for k, v in artefact.datasets.items() if k != "history/wave_activity"}
    write_artefact(out, "evolution", kept, config=dict(artefact.config, evolve=old),
                   seed=artefact.seed, inputs=artefact.inputs, meta=artefact.meta,
                   summary=artefact.summary)
    record = read_evolution(out)
    assert record.evolve.effort_cost == 0.0 and record.evolve.win_height == "ball"
    waves = record.state.history_wave_activity
    assert len(waves) == len(record.state.history_evaluation) and np.all(np.isnan(waves))


def test_the_effort_cost_is_an_option_scored_as_stored(runner, tmp_path):
    """On the busy trace, where mutants win: a won best's stored score is its rise plus the
    bending it saved, as its replay measures them; the fitness stays the paper's; a negative
    cost is one line."""
    out, trace = tmp_path / "e.h5", ROOT / "traces" / "high.h5"
    run = runner.invoke(app, evolve_args(trace, out, "--evaluations", "4", "--workers", "1",
                                         "--effort-cost", "0.5", "--seed", "3"))
    assert run.exit_code == 0, run.output
    summary, state = json.loads(run.stdout), read_evolution(out).state
    assert summary["won"], "the test needs a won best (seed 3 wins at evaluation 2)"
    assert summary["best_wave_activity"] == state.history_wave_activity[-1] > 0.0
    replayed = replay_evolved(out).summary
    assert replayed["fitness"] == state.parent_fitness
    assert replayed["wave_activity"] == state.history_wave_activity[-1]
    chosen = evolved_robot(out)
    saved = bending_saved(chosen.problem.trace, replay_evolved(out).result)
    assert state.parent_score == replayed["rise_m"] + 0.5 * saved
    line = one_error_line(runner.invoke(app, evolve_args(trace, tmp_path / "x.h5",
                                                         "--evaluations", "2",
                                                         "--effort-cost", "-1")))
    assert "effort_cost must be >= 0" in line and not (tmp_path / "x.h5").exists()


def test_mutation_sizes_are_options_and_must_be_positive(runner, short_trace, tmp_path):
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "2", "--workers",
                                          "1", "--mutation-size", "0.05",
                                          "--w3-mutation-size", "0.3")).exit_code == 0
    evolve = read_evolution(out).evolve
    assert (evolve.mutation_size, evolve.w3_mutation_size) == (0.05, 0.3)
    for size in ("--w3-mutation-size", "--touch-mutation-size"):
        line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "x.h5",
                                                             "--evaluations", "2", size, "0")))
        assert "mutation sizes must be positive" in line and not (tmp_path / "x.h5").exists()


def test_the_touch_gene_takes_its_own_mutation_size(runner, short_trace, tmp_path):
    """--touch-mutation-size sets the touch threshold's step alone (W3's and the wave genes'
    are their own); a run made before it existed stepped the threshold by mutation_size, and
    read back it still does, so its accepted chromosomes rebuild exactly."""
    layout = GeneLayout.for_robot(initiator_gene=True, touch_gene=True)
    blocks = layout.unravel(EvolveConfig(touch_mutation_size=0.5).widths(layout))
    assert blocks["flop5_touch"].item() == 0.5 and np.all(blocks["wave_w0"] == 0.1)
    assert blocks["flop5_ball"].item() == EvolveConfig.w3_mutation_size
    assert layout.unravel(EvolveConfig().widths(layout))["flop5_touch"].item() == 0.1
    out = tmp_path / "t.h5"  # as an older run behaved: the threshold stepped by mutation_size
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "30", "--seed",
                                          "1", "--workers", "1", "--touch-gene",
                                          "--mutation-size", "0.05",
                                          "--touch-mutation-size", "0.05")).exit_code == 0
    made_before(out, "touch_mutation_size")
    record = read_evolution(out)
    assert record.evolve.touch_mutation_size == record.evolve.mutation_size == 0.05
    touch = record.layout.names().index("flop5_touch[0,0]")
    assert record.state.parent[touch] != record.initial[touch]  # the threshold did move
    rebuilt = chromosome_at(record.initial, record.state.history_evaluation[1:], record.evolve,
                            record.seed, record.evolve.widths(record.layout))
    assert np.array_equal(rebuilt, record.state.parent)


def every_entry_replays(runner, run: Path, entries: int) -> None:
    """``anc replay RUN --accepted K`` for each of the history's ``entries``: each rebuilt
    chromosome scores its stored fitness, exactly."""
    for accepted in range(entries):
        replayed = runner.invoke(app, ["replay", str(run), "--accepted", str(accepted),
                                       "--json", "-q"])
        summary = json.loads(replayed.stdout)
        assert summary["fitness"] == summary["stored_fitness"], accepted


def test_a_run_whose_touch_step_grows_resumes_on_two_workers_to_the_serial_run_and_replays(
        runner, short_trace, tmp_path):
    """--touch-patience (and --w3-patience) through the command: two legs on two workers end
    where one serial leg does (the stall is the history's, not the process's), the options
    are stored, and every accepted chromosome replays to its stored fitness (rebuilt with its
    grown steps)."""
    options = ["--seed", "1", "--touch-gene", "--touch-patience", "2", "--w3-patience", "3"]
    legs, serial, _, _ = legs_and_serial(runner, short_trace, tmp_path, options, 12, 30)
    assert same_run(legs, serial)
    record = read_evolution(serial)
    assert record.evolve.touch_patience == 2 and record.evolve.w3_patience == 3
    history = record.state.history_evaluation
    gaps = np.diff(history)
    assert len(history) >= 3 and gaps.max() > 3, "the test needs mutants asked after a stall"
    every_entry_replays(runner, serial, len(history))
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "x.h5",
                                                         "--evaluations", "2", "--strategy",
                                                         "cma", "--touch-patience", "3")))
    assert "--touch-patience" in line and not (tmp_path / "x.h5").exists()


def test_the_initiator_gene_is_evolved_stored_and_replayed(runner, short_trace, tmp_path):
    """--initiator-gene: 193 genes, the last one (the 5-flop's ball weight) starting at the
    fixed weight and mutated like a W3 gene; the history rebuilds, the replay measures the
    stored fitness, and resuming without the option is refused."""
    out = tmp_path / "e.h5"
    result = runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "30",
                                            "--workers", "1", "--initiator-gene"))
    assert result.exit_code == 0, result.output
    record = read_evolution(out)
    assert record.controller.initiator_gene and record.layout.size == 193
    assert record.layout.names()[-1] == "flop5_ball[0,0]"
    assert record.initial[-1] == record.controller.ball_weight
    info = json.loads(runner.invoke(app, ["info", str(out), "--json"]).stdout)
    assert info["datasets"]["best"]["shape"] == [193]
    widths = record.evolve.widths(record.layout)
    assert widths[-1] == record.evolve.w3_mutation_size
    moved = [i for i in range(1, record.state.evaluations + 1)
             if mutation(widths, record.evolve, record.seed, i)[-1] != 0.0]
    assert moved, "no mutant of the run changed the initiator gene"
    for accepted in (None, len(record.state.history_fitness) - 1):
        args = ["replay", str(out), "--json"] + ([] if accepted is None else
                                                 ["--accepted", str(accepted)])
        replayed = json.loads(runner.invoke(app, args).stdout)
        assert replayed["fitness"] == replayed["stored_fitness"]
    before = out.read_bytes()
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, out, "--evaluations",
                                                         "31", "--resume")))
    assert "was run with initiator_gene on, not off" in line and out.read_bytes() == before


def test_the_ball_weight_is_set_stored_and_replayed(runner, short_trace, tmp_path):
    """--ball-weight sets the 5-flop's weight from presence (fixed, or the initiator gene's
    start): the artefact's controller config holds it, the replay plays with it (the stored
    fitness again), resuming with another weight is refused, and a negative one is one line."""
    fixed, gene = tmp_path / "fixed.h5", tmp_path / "gene.h5"
    for out, extra in ((fixed, ()), (gene, ("--initiator-gene",))):
        result = runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "6",
                                                "--workers", "1", "--ball-weight", "0",
                                                *extra))
        assert result.exit_code == 0, result.output
        record = read_evolution(out)
        assert record.controller.ball_weight == 0.0
        replayed = json.loads(runner.invoke(app, ["replay", str(out), "--json"]).stdout)
        assert replayed["fitness"] == replayed["stored_fitness"]
    assert read_evolution(gene).initial[-1] == 0.0
    before = fixed.read_bytes()
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, fixed, "--evaluations",
                                                         "7", "--resume")))
    assert "was run with ball_weight 0.0, not 0.2" in line and fixed.read_bytes() == before
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "n.h5",
                                                         "--evaluations", "2",
                                                         "--ball-weight", "-1")))
    assert "--ball-weight" in line and not (tmp_path / "n.h5").exists()


def test_the_gene_layout_is_read_from_the_run_not_rebuilt_from_defaults(runner, short_trace,
                                                                         tmp_path):
    """A wave net with 7 hidden units (not genome's default 9) gives 16 x 3 + 16 x 7 = 160
    genes: the run reads back with that layout, and its accepted chromosomes rebuild with
    widths of that shape and replay to their stored fitness."""
    from anc_cli.brain.mlp import init_mlp
    from anc_cli.brain.training import Pretrained
    from anc_cli.store.weights import write_weights

    weights = tmp_path / "nets"
    weights.mkdir()
    for name in ("timing", "position", "presence"):
        shutil.copy(GOLDEN / f"{name}.h5", weights / f"{name}.h5")
    net = init_mlp([16, 7, 16], np.random.default_rng(5))
    write_weights(weights / "wave.h5", Pretrained("wave", net, np.ones(2), {}, []),
                  WorldConfig(), seed=5)
    out = tmp_path / "e.h5"
    args = ["evolve", "--trace", str(short_trace), "--weights-dir", str(weights), "--out",
            str(out), "--quiet", "--json", "--evaluations", "6", "--workers", "1",
            "--w3-mutation-size", "2.0"]
    assert runner.invoke(app, args).exit_code == 0
    record = read_evolution(out)
    assert record.layout == GeneLayout.for_robot(16, 7) and record.state.parent.shape == (160,)
    assert record.evolve.widths(record.layout).shape == (160,)
    assert len(record.state.history_evaluation) >= 2, "the test needs an accepted mutant"
    for accepted, stored in enumerate(record.state.history_fitness):
        replayed = runner.invoke(app, ["replay", str(out), "--accepted", str(accepted),
                                       "--json"])
        assert replayed.exit_code == 0, replayed.output
        assert json.loads(replayed.stdout)["fitness"] == stored


@pytest.mark.parametrize("layout, problem", [
    ({"blocks": [{"name": "w3", "shape": [16, 3]}]}, "not w3, wave_w0"),
    ({"blocks": [{"name": "w3", "shape": [16, 3]}, {"name": "wave_w0", "shape": [16, 9]},
                 {"name": "mystery", "shape": [1, 1]}]}, "unknown gene block 'mystery'"),
    ({"blocks": [{"name": "w3", "shape": [12, 3]}, {"name": "wave_w0", "shape": [12, 9]}]},
     "does not fit a 16-joint robot"),
    ({"blocks": [{"name": "w3", "shape": [16, 3]}, {"name": "wave_w0", "shape": [16, 9]},
                 {"name": "flop5_ball", "shape": [1, 1]}]}, "disagree on the initiator gene"),
    ({"blocks": [{"name": "w3", "shape": [16, 3]}, {"name": "wave_w0", "shape": [16, 9]}],
      "size": 190}, "add up to 192, not 190"),
])
def test_a_bad_stored_layout_is_one_line_naming_the_file(runner, short_trace, tmp_path, layout,
                                                         problem):
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "2", "--workers",
                                          "1")).exit_code == 0
    artefact = read_artefact(out)
    write_artefact(out, "evolution", artefact.datasets,
                   config=dict(artefact.config, layout=layout), seed=artefact.seed,
                   inputs=artefact.inputs, meta=artefact.meta, summary=artefact.summary)
    before = out.read_bytes()
    result = runner.invoke(app, ["replay", str(out)])
    assert result.exit_code == 2 and problem in result.stderr
    assert str(out) in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert out.read_bytes() == before


@pytest.mark.parametrize(("children", "compare"), [(1, "stored"), (2, "mean")])
def test_four_workers_guess_ahead_throw_guesses_away_and_change_nothing(
        runner, short_trace, tmp_path, children, compare):
    """Issue 20, item 3: with 4 workers the run keeps generations in flight, throws some away
    at an acceptance, and still ends where 1 worker ends: every dataset and every count."""
    summaries = {}
    for workers in ("1", "4"):
        result = runner.invoke(app, evolve_args(short_trace, tmp_path / f"w{workers}.h5",
                                                "--evaluations", "16", "--seed", "2",
                                                "--children", str(children), "--compare",
                                                compare, "--workers", workers))
        assert result.exit_code == 0, result.output
        summaries[workers] = json.loads(result.stdout)
    assert same_run(tmp_path / "w1.h5", tmp_path / "w4.h5")
    one, four = read_artefact(tmp_path / "w1.h5").meta, read_artefact(tmp_path / "w4.h5").meta
    assert {k: v for k, v in one.items() if k != "elapsed_s"} == \
        {k: v for k, v in four.items() if k != "elapsed_s"}
    assert one["accepted"] >= 1
    assert summaries["1"]["lookahead_discarded"] == 0 < summaries["4"]["lookahead_discarded"]


def test_resume_refuses_a_changed_trace_or_climber_and_keeps_the_file(runner, short_trace,
                                                                     tmp_path):
    trace = tmp_path / "short.h5"
    shutil.copy(short_trace, trace)
    out = tmp_path / "e.h5"
    assert runner.invoke(app, evolve_args(trace, out, "--evaluations", "2",
                                          "--workers", "1")).exit_code == 0
    before = out.read_bytes()
    climber = one_error_line(runner.invoke(app, evolve_args(trace, out, "--evaluations", "4",
                                                            "--children", "2", "--resume")))
    assert climber.endswith("was run with children 1, not 2 (--resume continues the same run "
                            "only)")
    controller = one_error_line(runner.invoke(app, evolve_args(trace, out, "--evaluations", "4",
                                                               "--touch-gene", "--resume")))
    assert "was run with touch_gene off, not on" in controller
    changed = read_trace(trace)
    write_trace(trace, dataclasses.replace(changed, move=-changed.move), seed=1)
    line = one_error_line(runner.invoke(app, evolve_args(trace, out, "--evaluations", "4",
                                                         "--resume")))
    assert "was run on another short.h5" in line
    assert out.read_bytes() == before


def test_more_workers_than_cores_is_warned_of_and_changes_nothing(runner, short_trace,
                                                                  tmp_path, monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    result = runner.invoke(app, evolve_args(short_trace, tmp_path / "e.h5", "--evaluations",
                                            "2", "--workers", "2"))
    assert result.exit_code == 0, result.output
    assert "--workers 2 is more than this machine's 1 cores" in result.stderr
