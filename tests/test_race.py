"""Racing: a mutant that can no longer reach the bar plays no more games, and the run is the
same to the bit (anc_cli.evolve.race)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from anc_cli.brain.genome import TOUCH
from anc_cli.cli import app
from anc_cli.config import ControllerConfig
from anc_cli.evolve import driver
from anc_cli.evolve.climber import ClimbState, HillClimber
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.driver import Evaluator, run
from anc_cli.evolve.fitness import Evaluation, evaluate, raced_out
from anc_cli.evolve.presets import PRESETS
from anc_cli.evolve.race import Race, game_ceiling, most_score, raceable, score_ceiling
from anc_cli.evolve.stop import StopRule
from anc_cli.evolve.worker import GameWatch, RacedOutGame
from anc_cli.sim.game import LOST, WON, exit_height
from anc_cli.stages.evolve import EvolveRequest, initial_of, layout_of, load_problem, stop_rule
from anc_cli.store.trace import read_trace, write_trace
from tests.test_evolve import evolve_args, one_error_line

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"
# make all's scoring (wins at the exit, a price on bending), two mutants a generation and big
# W3 steps, so that a short run accepts some mutants and drops the ball with others
RACED = EvolveConfig(win_height="exit", effort_cost=0.02, children=2, w3_mutation_size=1.0)
EVALUATIONS = 12


def cut(trace, after_release: int = 400):
    end = trace.release_tick + after_release
    return dataclasses.replace(trace, move=trace.move[:end], bend=trace.bend[:end])


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    return three_partners(tmp_path_factory.mktemp("race"))


def three_partners(folder: Path):
    """Three partners of the shipped low training set, each cut to 6.7 s after its release
    (written into ``folder``), with the partner robots' wiring (the touch gene, the latch, no
    presence weight)."""
    paths = []
    for name in ("bot-101.h5", "bot-102.h5", "bot-103.h5"):
        paths.append(write_trace(folder / name,
                                 cut(read_trace(ROOT / "traces" / "low" / "train" / name)),
                                 seed=1))
    controller = ControllerConfig(initiator_gene=True, touch_gene=True, latch_weight=1.0,
                                  ball_weight=0.0)
    return load_problem(tuple(paths), GOLDEN, controller, seed=3)[0]


def lifter(problem) -> np.ndarray:
    """The initial chromosome with every W3 row favouring *right*: a parent that lifts the
    ball out, so that a mutant which drops it is behind after one game."""
    layout = layout_of(problem)
    blocks = layout.unravel(initial_of(problem))
    blocks["w3"] = np.tile([0.0, 0.0, 3.0], (problem.trace.world.n_joints, 1))
    return layout.ravel(blocks)


def climb(problem, cfg: EvolveConfig, workers: int, race: bool,
          skipped: list[int] | None = None) -> ClimbState:
    """The state after a short run (and, into ``skipped``, the games it did not play)."""
    genes = lifter(problem)
    state = ClimbState.start(genes, evaluate(problem, genes, 0), cfg)
    climber = HillClimber(cfg, state, 3, cfg.widths(layout_of(problem)))
    with Evaluator(problem, workers) as evaluator:
        run(climber, evaluator, StopRule(evaluations=EVALUATIONS), race=race)
    if skipped is not None:
        skipped.append(evaluator.skipped)
    return climber.state


def same_state(a: ClimbState, b: ClimbState) -> None:
    assert np.array_equal(a.parent, b.parent)
    for field in dataclasses.fields(ClimbState):
        if field.name != "parent":
            assert getattr(a, field.name) == getattr(b, field.name), field.name


@pytest.fixture(scope="module")
def unraced(problem):
    """The run without racing, every game it played kept: (state, games)."""
    played: list[tuple[int, Evaluation]] = []
    plain = driver.play_candidate

    def keep(problem, candidate, partner, on_tick=None):
        game = plain(problem, candidate, partner, on_tick)
        played.append((partner, game))
        return game

    driver.play_candidate = keep
    try:
        state = climb(problem, RACED, 1, race=False)
    finally:
        driver.play_candidate = plain
    return state, played


def test_no_game_scores_above_its_partners_ceiling(problem, unraced):
    _, played = unraced
    outcomes = {game.outcome for _, game in played}
    assert WON in outcomes and (LOST in outcomes or None in outcomes)  # both kinds were played
    for partner, game in played:
        assert game.score(RACED) <= score_ceiling(problem.traces[partner], RACED)
    won = [(k, g) for k, g in played if g.outcome == WON]
    # the ceiling is close: a won game stands within the slack and its bending of it
    assert min(score_ceiling(problem.traces[k], RACED) - g.score(RACED) for k, g in won) < 0.2


def test_a_raced_run_is_the_run_and_plays_fewer_games(problem, unraced, monkeypatch):
    state, played = unraced
    count = []
    plain = driver.play_candidate

    def counted(problem, candidate, partner, on_tick=None):
        count.append(partner)
        return plain(problem, candidate, partner, on_tick)

    monkeypatch.setattr(driver, "play_candidate", counted)
    skipped: list[int] = []
    raced = climb(problem, RACED, 1, race=True, skipped=skipped)
    same_state(raced, state)
    assert state.accepted > 0
    assert len(count) < len(played)  # some mutant lost a game and played no more
    assert skipped == [len(played) - len(count)]  # and the run says how many it skipped


def test_a_raced_run_on_two_workers_is_the_serial_run(problem, unraced):
    same_state(climb(problem, RACED, 2, race=True), unraced[0])


def test_the_lower_quartile_races_too(problem):
    """(The worst game's pool is raced by the same rule, and is exact more plainly.)"""
    cfg = dataclasses.replace(RACED, pool_score="q25")
    same_state(climb(problem, cfg, 1, race=True), climb(problem, cfg, 1, race=False))


def test_an_effort_resolution_races_too(problem, unraced):
    """(A saving rounded to --effort-resolution is raced by the same rule: every game stays
    under its ceiling, and the raced run is the run.)"""
    cfg = dataclasses.replace(RACED, effort_resolution=0.01)
    for partner, played in unraced[1]:
        assert played.score(cfg) <= score_ceiling(problem.traces[partner], cfg)
    same_state(climb(problem, cfg, 1, race=True), climb(problem, cfg, 1, race=False))


def game(score: float) -> Evaluation:
    """A won game whose score is ``score`` under RACED (no bending saved: the exit rise)."""
    return Evaluation(index=1, fitness=score, outcome=WON, ticks=1, rise=score,
                      exit_rise=score)


def test_a_mutant_is_out_once_its_ceilings_cannot_reach_the_bar():
    race = Race(bar=0.9, ceilings=(1.0, 1.0, 1.0), cfg=RACED)
    assert not race.lost([None, None, None])
    assert not race.lost([game(0.75), None, None])  # (0.75 + 2) / 3 > 0.9
    assert race.lost([game(0.65), None, None])  # (0.65 + 2) / 3 < 0.9
    assert race.lost([game(1.0), game(0.5), None])
    worst = Race(bar=0.9, ceilings=(1.0, 1.0, 1.0), cfg=dataclasses.replace(RACED,
                                                                             pool_score="min"))
    assert worst.lost([None, game(0.89), None]) and not worst.lost([game(0.9), None, None])


def test_a_raced_out_mutant_scores_below_every_bar():
    out = raced_out([game(0.3)])
    assert out.raced_out and out.score(RACED) == -math.inf and math.isnan(out.rise)


def test_racing_is_taken_only_where_it_is_exact(problem):
    assert raceable(problem, RACED)
    assert not raceable(problem, dataclasses.replace(RACED, win_height="ball"))
    assert not raceable(problem, dataclasses.replace(RACED, compare="mean"))
    assert not raceable(problem, dataclasses.replace(RACED, strategy="cma", children=1))
    alone = dataclasses.replace(problem, traces=problem.traces[:1])
    assert not raceable(alone, RACED)


# ------------------------------------------------------------- within a game (one partner)
# a price on bending that, in games cut to 6.7 s, lifts a win's score above any game not won
# (the 5 cm of slack), as make all's 0.02 does in its 20 s games
ALONE_STORED = dataclasses.replace(RACED, children=2, effort_cost=0.2)
# experiment 1's comparison: the parent replayed beside each mutant, heights to 1 cm
ALONE_MEAN = dataclasses.replace(ALONE_STORED, children=1, compare="mean", resolution=0.01)
COARSE = dataclasses.replace(ALONE_MEAN, effort_resolution=0.01)  # the saving to 1 cm too
ALONE_PAIRED = dataclasses.replace(ALONE_MEAN, compare="paired")  # the replay itself the bar
# bending priced per second: the ceiling holds (below), but beside these waving parents no game
# spends the most less their saving before it ends, so none is stopped
ALONE_RATE = dataclasses.replace(ALONE_MEAN, effort_basis="rate")
ALONE_CLOCK = dataclasses.replace(ALONE_RATE, effort_clock=0.3)  # a price on a win's time too
# a clock that bites in these short games: beside the lifter (won at 5.4 s of 6.7, bending
# 0.23) a game still in play near the trace's end can no longer reach the bar only by the
# clock's price of its time (bending alone, it could until the end); mutants varied enough
# for some to be slower
ALONE_TIMED = dataclasses.replace(ALONE_RATE, effort_cost=2.0, effort_clock=0.25,
                                  mutation_size=0.5)


@pytest.fixture(scope="module")
def alone(problem):
    """The first partner alone: a run against one trace."""
    return dataclasses.replace(problem, traces=problem.traces[:1])


def watched_games(alone, ceiling, count: int):
    """The games of ``count`` mutants of the lifter (a wide random step each), each with the
    watch that followed it and ``ceiling`` at every tick after the release, as the watch
    works it out: (game, watch, ceilings)."""
    genes = lifter(alone)
    for index in range(1, count + 1):
        mutant = genes + np.random.default_rng(index).normal(0, 0.5, genes.size)
        ceilings: list[float] = []
        watch = GameWatch(ceiling, lambda: None)

        def seen(world, outputs, action, watch=watch, ceilings=ceilings):
            watch(world, outputs, action)
            if world.released:
                played_s = (world.tick - world.release_tick) * ceiling.dt
                ceilings.append(ceiling.at(watch.spent_s, played_s))

        yield evaluate(alone, mutant, index, seen), watch, ceilings


def test_a_games_ceiling_holds_and_its_bending_adds_up_as_the_game_counts_it(alone):
    """The watch's bending spent at a game's end is the game's own (wave activity times its
    ticks after the release), and no game scores above the ceiling at any tick."""
    ceiling = game_ceiling(alone, ALONE_MEAN)
    for game, watch, ceilings in watched_games(alone, ceiling, 5):
        spent = game.wave_activity * (game.ticks - alone.trace.release_tick) * ceiling.dt
        assert watch.spent_s == pytest.approx(spent, rel=1e-12, abs=1e-12)
        assert game.score(ALONE_MEAN) <= min(ceilings)
        if game.outcome == WON:
            assert game.score(ALONE_MEAN) == pytest.approx(ceiling.at(spent), abs=1e-12)
        assert game.score(COARSE) <= game_ceiling(alone, COARSE).at(spent)  # rounded saving
        assert game.score(ALONE_RATE) <= min(ceilings)  # the saving at its rate
        assert game.score(ALONE_CLOCK) <= min(ceilings)  # and less a price on its time
        if game.outcome == WON:  # which a won game played after its release
            assert game.score(ALONE_CLOCK) < game.score(ALONE_RATE)


def test_both_ceilings_hold_a_win_whose_saving_rounds_up(alone):
    """A win that bent nothing after the release saves all the trace allows; with the
    effort gain rounded up by 0.4 of an --effort-resolution step it still scores under the
    partner's ceiling and the in-game one, which allow half a step for it."""
    most_s = game_ceiling(alone, ALONE_MEAN).most_s
    step = ALONE_MEAN.effort_cost * most_s / 1.6  # the gain is 1.6 steps: rounded to 2
    cfg = dataclasses.replace(ALONE_MEAN, effort_resolution=step)
    exit_rise = exit_height(alone.trace.world) - alone.trace.ball_start[1]
    thrifty = Evaluation(index=1, fitness=exit_rise, outcome=WON, ticks=1, rise=exit_rise,
                         bending_saved_s=most_s, exit_rise=exit_rise)
    gain = thrifty.score(cfg) - thrifty.score(dataclasses.replace(cfg, effort_cost=0.0))
    assert gain == pytest.approx(2 * step)  # above the unrounded 1.6 steps
    assert thrifty.score(cfg) <= score_ceiling(alone.trace, cfg)
    assert thrifty.score(cfg) <= game_ceiling(alone, cfg).at(0.0)


@pytest.mark.parametrize("cfg", [ALONE_STORED, ALONE_MEAN, ALONE_PAIRED, ALONE_TIMED],
                         ids=["stored", "mean", "paired", "clock"])
def test_a_run_against_one_partner_is_raced_within_its_games_and_is_the_run(alone, cfg):
    """Against one trace a mutant's game stops once its ceiling is below the bar (with the
    parent replayed, once the replay has ended): the same run, serial and on two workers,
    with games stopped."""
    skipped: list[int] = []
    plain = climb(alone, cfg, 1, race=False)
    same_state(climb(alone, cfg, 1, race=True, skipped=skipped), plain)
    assert skipped[0] > 0, "the test needs games stopped"
    same_state(climb(alone, cfg, 2, race=True), plain)


def ticks_played(alone, cfg, ceiling, monkeypatch) -> tuple[ClimbState, int]:
    """A raced in-process run of ``cfg`` with ``ceiling`` as its in-game ceiling, and the ticks
    its mutants' games played (those raced out up to where they stopped)."""
    played = [0]
    plain = driver.play_candidate

    def counted(problem, candidate, partner, on_tick=None):
        try:
            game = plain(problem, candidate, partner, on_tick)
        except RacedOutGame as out:
            played[0] += out.ticks
            raise
        played[0] += game.ticks if not candidate.parent else 0
        return game

    monkeypatch.setattr(driver, "play_candidate", counted)
    monkeypatch.setattr(driver, "game_ceiling", lambda problem, cfg: ceiling)
    state = climb(alone, cfg, 1, race=True)
    monkeypatch.undo()
    return state, played[0]


def test_the_race_within_a_game_takes_the_clocks_price_of_the_time_played(alone, monkeypatch):
    """With --effort-clock a game in play has spent the clock's price of its time so far too
    (a win's time only grows): its ceiling is that much lower, exact (at a won game's end it
    is the game's score), and the run is the same with fewer ticks played than where the
    ceiling leaves the clock out."""
    ceiling = game_ceiling(alone, ALONE_CLOCK)
    assert ceiling.clock == ALONE_CLOCK.effort_clock
    assert game_ceiling(alone, ALONE_RATE).clock == 0.0
    for game, _, ceilings in watched_games(alone, ceiling, 3):
        assert game.score(ALONE_CLOCK) <= min(ceilings)
        if game.outcome == WON:
            assert game.score(ALONE_CLOCK) == pytest.approx(ceilings[-1], abs=1e-12)
    plain = climb(alone, ALONE_TIMED, 1, race=False)
    ceiling = game_ceiling(alone, ALONE_TIMED)
    timed, fewer = ticks_played(alone, ALONE_TIMED, ceiling, monkeypatch)
    untimed, more = ticks_played(alone, ALONE_TIMED, dataclasses.replace(ceiling, clock=0.0),
                                 monkeypatch)
    same_state(timed, plain)
    same_state(untimed, plain)
    assert fewer < more


def test_the_race_within_a_game_is_taken_only_where_it_is_exact(alone, problem):
    assert game_ceiling(alone, ALONE_MEAN) is not None
    assert game_ceiling(problem, ALONE_MEAN) is None  # several partners: raced by games
    assert game_ceiling(alone, dataclasses.replace(ALONE_MEAN, win_height="ball")) is None


# the partner-pool robots' scoring and wiring (make all's `--preset partners`)
PARTNERS, PARTNER_WIRING, _ = PRESETS["partners"].configs()


@pytest.fixture(scope="module")
def busy():
    """Three partners of the shipped busy training set, whole (two bots and a game by hand),
    with the partner robots' wiring."""
    paths = tuple(ROOT / "traces" / "high" / "train" / name
                  for name in ("bot-201.h5", "bot-202.h5", "hand-16.h5"))
    return load_problem(paths, GOLDEN, PARTNER_WIRING, seed=3)[0]


def stander(problem) -> np.ndarray:
    """The initial chromosome with its touch threshold above every summed reading a game
    gives (5 against at most 3.9): the wave never starts and the robot stands straight."""
    layout = layout_of(problem)
    blocks = layout.unravel(initial_of(problem))
    blocks[TOUCH] = np.full_like(blocks[TOUCH], 5.0)
    return layout.ravel(blocks)


def test_standing_straight_beside_busy_partners_scores_the_most_any_chromosome_can(busy,
                                                                                   problem):
    """Busy partners lift the ball out alone: a robot that does not bend wins every game and
    saves all the bending the traces allow, and that is most_score, to the bit. A robot that
    waves scores less; beside passive partners standing straight wins nothing."""
    most = most_score(busy, PARTNERS)
    standing = evaluate(busy, stander(busy), 0)
    assert [game.outcome for game in standing.games] == [WON] * 3
    assert standing.wave_activity == 0.0 and standing.score(PARTNERS) == most
    waving = evaluate(busy, initial_of(busy), 0)
    assert waving.wave_activity > 0.1 and waving.score(PARTNERS) < most
    passive = evaluate(problem, stander(problem), 0)
    assert WON not in [game.outcome for game in passive.games]
    assert passive.score(PARTNERS) < most_score(problem, PARTNERS)
    assert most_score(busy, dataclasses.replace(PARTNERS, win_height="ball")) is None


def stander_runs(busy, cfg: EvolveConfig) -> list[tuple[list[str], ClimbState]]:
    """Two runs of 4 mutants from the standing robot beside the busy partners, with
    until_unbeatable (the climber given the bound, as the stage gives it) and without: each
    run's stop reasons and its final state."""
    most = most_score(busy, cfg)
    runs = []
    for until in (True, False):
        genes = stander(busy)
        state = ClimbState.start(genes, evaluate(busy, genes, 0), cfg)
        climber = HillClimber(cfg, state, 3, cfg.widths(layout_of(busy)),
                              cfg.grows(layout_of(busy)), genes, most if until else None)
        with Evaluator(busy, 1) as evaluator:
            runs.append((run(climber, evaluator, StopRule(evaluations=4, until_unbeatable=until,
                                                          most=most)), state))
    return runs


def test_a_run_ends_once_its_parent_scores_the_most_any_can(busy):
    """With until_unbeatable a run whose parent scores most_score ends before its budget;
    without it, from the same parent, its mutants only tie it (nothing scores more)."""
    most = most_score(busy, PARTNERS)
    (fired, stopped), (spent, went_on) = stander_runs(busy, PARTNERS)
    assert stopped.evaluations == 0 and fired == [f"score {most:.5f} is the most any "
                                                  "chromosome can score"]
    assert spent == ["evaluations 4 >= 4"] and went_on.evaluations == 4
    assert max(went_on.history_score) == most == went_on.parent_score


def test_with_the_parent_replayed_a_run_ends_once_three_replays_score_the_most(busy):
    """Under --compare mean a parent at the most is kept, not replaced by the mutants that tie
    it, so its replays build its mean: the run ends once 3 of them (its own draw and two
    replays) average the most, two generations of one mutant in. Without the bound, each tie
    replaces the parent and starts its mean again from one draw."""
    cfg = dataclasses.replace(PARTNERS, compare="mean", restart_unwon=0, children=1)
    most = most_score(busy, cfg)
    (fired, held), (spent, went_on) = stander_runs(busy, cfg)
    assert held.evaluations == 2 and held.accepted == 0 and held.parent_samples == 3
    assert fired == [f"score {held.parent_score:.5f} over 3 replays is the most any "
                     "chromosome can score"]
    assert spent == ["evaluations 4 >= 4"] and went_on.accepted == 4
    assert went_on.parent_samples == 1 and went_on.parent_score == most


def test_until_unbeatable_needs_wins_scored_at_the_exit(busy, runner, short_trace, tmp_path):
    request = EvolveRequest(traces=(short_trace,), weights_dir=GOLDEN, out=tmp_path / "x.h5",
                            stop=StopRule(evaluations=3, until_unbeatable=True))
    with pytest.raises(ValueError, match="win_height='exit'"):
        stop_rule(request, busy)
    exits = dataclasses.replace(request, evolve=PARTNERS)
    assert stop_rule(exits, busy).most == most_score(busy, PARTNERS)
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "y.h5",
                                                         "--evaluations", "3",
                                                         "--until-unbeatable")))
    assert "--until-unbeatable needs --win-height exit" in line
    assert not (tmp_path / "y.h5").exists()


def test_until_unbeatable_refuses_a_price_on_a_wins_time(busy, runner, short_trace, tmp_path):
    """With --effort-clock a win scores less the longer it plays, and no least time is known
    that a game reaches: there is no most, so the stop is refused (it would never fire)."""
    clocked = dataclasses.replace(PARTNERS, effort_clock=0.15)
    assert most_score(busy, clocked) is None
    request = EvolveRequest(traces=(short_trace,), weights_dir=GOLDEN, out=tmp_path / "x.h5",
                            evolve=clocked, stop=StopRule(evaluations=3, until_unbeatable=True))
    with pytest.raises(ValueError, match="no effort_clock"):
        stop_rule(request, busy)
    line = one_error_line(runner.invoke(app, evolve_args(
        short_trace, tmp_path / "y.h5", "--evaluations", "3", "--preset", "partners",
        "--effort-clock", "0.15")))
    assert "--until-unbeatable cannot be given with --effort-clock" in line
    assert not (tmp_path / "y.h5").exists()
