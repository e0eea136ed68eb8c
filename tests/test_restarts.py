"""Restarts (``--restart-after``, ``--climb-length``): a run of several climbs, each from the
initial chromosome, the best climb's parent its result; reproducible, resumable, replayable."""

from __future__ import annotations

import json

import numpy as np
import pytest

from anc_cli.cli import app
from anc_cli.evolve.climber import ClimbState, HillClimber, chromosome_at, last_rises, mutation
from anc_cli.evolve.config import EvolveConfig
from anc_cli.sim.game import WON
from anc_cli.store.evolution import read_evolution
from tests.test_evolve import (
    every_entry_replays,
    evolve_args,
    legs_and_serial,
    one_error_line,
    result,
    same_run,
)

GENES = 6


def climb(cfg: EvolveConfig, rises: dict[int, float], mutants: int, seed: int = 2,
          initial: np.ndarray | None = None, won: frozenset[int] = frozenset()
          ) -> tuple[HillClimber, list[np.ndarray]]:
    """A (1+1) run of ``mutants`` mutants on a made-up score (mutant i rises ``rises[i]``, any
    other -1; those in ``won`` win their game), and the parent after each generation."""
    initial = np.arange(GENES, dtype=float) if initial is None else initial
    state = ClimbState.start(initial, result(0, 0.0), cfg)
    climber = HillClimber(cfg, state, seed, np.full(GENES, 0.1), initial=initial)
    parents = []
    for i in range(1, mutants + 1):
        (candidate,) = climber.ask()
        assert candidate.index == i
        climber.tell([candidate], [result(i, rises.get(i, -1.0),
                                          outcome=WON if i in won else None)])
        parents.append(state.parent.copy())
    return climber, parents


def test_a_stalled_climb_ends_and_the_next_starts_from_the_initial_chromosome():
    """--restart-after 4: mutant 2 rises (0.3), 3..6 do not, so the climb ends at 6 and the
    next starts from the initial chromosome; its mutant 9 rises to 0.5, the run's best. An
    accepted tie does not end a stall, and the step rebuilds every entry exactly."""
    cfg = EvolveConfig(restart_after=4)
    climber, parents = climb(cfg, {2: 0.3, 4: 0.3, 9: 0.5}, 14)
    state = climber.state
    initial = np.arange(GENES, dtype=float)
    assert np.array_equal(parents[5], initial)  # restarted after mutant 6
    assert state.history_evaluation == [0, 2, 4, 6, 9, 13]
    assert state.history_climb == [0, 0, 0, 1, 1, 2]
    assert state.version == 5 and state.accepted == 3  # two restarts, three acceptances
    assert last_rises(state.history_evaluation, state.history_score,
                      state.history_climb) == [0, 2, 2, 6, 9, 13]
    best = state.best()
    assert (best.at, best.index, best.score) == (4, 9, 0.5)
    assert np.array_equal(best.genes, state.champion)
    assert np.array_equal(best.genes, initial + mutation(np.full(GENES, 0.1), cfg, 2, 9))
    for k in range(len(state.history_evaluation)):
        rebuilt = chromosome_at(initial, state.history_evaluation[1:k + 1], cfg, 2,
                                np.full(GENES, 0.1), None, state.history_score[:k + 1],
                                state.history_climb[:k + 1])
        genes = {1: parents[1], 2: parents[3], 4: parents[8]}.get(k, initial)
        assert np.array_equal(rebuilt, genes), k


def test_a_climb_of_fixed_length_and_the_best_climb_kept():
    """--climb-length 5: climbs of mutants 1-5, 6-10, 11-15; the first climb's 0.4 is the
    best (the second's 0.2 and a tie of the third with it do not displace it: the earlier
    keeps it)."""
    cfg = EvolveConfig(climb_length=5)
    climber, _ = climb(cfg, {3: 0.4, 7: 0.2, 12: 0.4}, 15)
    state = climber.state
    assert state.history_evaluation == [0, 3, 5, 7, 10, 12, 15]
    assert state.history_climb == [0, 0, 1, 1, 2, 2, 3]
    assert state.best().index == 3 and state.champion_at == 1


def test_a_climb_that_wins_no_game_ends_and_one_that_wins_goes_on():
    """--restart-unwon 4: the first climb rises (0.2 at mutant 2) but wins nothing by its
    4th mutant, so it ends; the second's parent wins at mutant 6 and it climbs to the end."""
    cfg = EvolveConfig(restart_unwon=4)
    climber, _ = climb(cfg, {2: 0.2, 6: 0.9}, 20, won=frozenset({6}))
    state = climber.state
    assert state.history_evaluation == [0, 2, 4, 6] and state.history_climb == [0, 0, 1, 1]
    assert state.best().index == 6


def test_a_run_of_one_climb_is_the_run_it_always_was():
    """Without restarts the history has no climbs and the best is the parent."""
    climber, _ = climb(EvolveConfig(), {2: 0.3}, 8)
    state = climber.state
    assert state.history_climb == [] and state.champion is None
    assert state.best().index == 2 and np.array_equal(state.best().genes, state.parent)


def test_with_the_parent_replayed_climbs_are_ranked_by_the_mean_of_their_replays():
    """--compare mean --climb-length 2: the first climb's parent (mutant 1, 0.6 on its own
    draw) averages 0.4 with its replay when its climb ends, and that mean, with its two
    samples, is what the next climb's parent must beat: mutant 3's 0.5 is the best, though
    below the 0.6 the first had when it was kept; its replay brings it to 0.3, and the first
    climb's parent is the best again."""
    cfg = EvolveConfig(compare="mean", climb_length=2)
    initial = np.arange(GENES, dtype=float)
    state = ClimbState.start(initial, result(0, 0.0), cfg)
    climber = HillClimber(cfg, state, 2, np.full(GENES, 0.1), initial=initial)
    told = [(0.6, 0.0), (-1.0, 0.2), (0.5, 0.0), (-1.0, 0.1)]  # (mutant, parent's replay)
    bests = []
    for mutant, replay in told:
        batch = climber.ask()
        assert [c.parent for c in batch] == [False, True]
        climber.tell(batch, [result(batch[0].index, mutant), result(batch[1].index, replay)])
        best = state.best()
        bests.append((best.index, round(best.score, 9), best.samples))
    assert state.history_climb == [0, 0, 1, 1, 2]  # restarts after mutants 2 and 4
    assert bests == [(1, 0.6, 1), (1, 0.4, 2), (3, 0.5, 1), (1, 0.4, 2)]
    assert (state.champion_at, state.champion_score, state.champion_samples) == (1, 0.4, 2)


def test_restarts_need_the_hill_climber_with_stored_or_mean_scores():
    EvolveConfig(restart_after=5, compare="mean")
    for bad in ({"restart_after": 5, "compare": "paired"}, {"climb_length": 5, "strategy": "cma"},
                {"restart_after": -1}):
        with pytest.raises(ValueError):
            EvolveConfig(**bad)
    with pytest.raises(ValueError, match="initial"):
        HillClimber(EvolveConfig(climb_length=3), ClimbState.start(np.zeros(2), result(0, 0.0),
                                                                    EvolveConfig()),
                    0, np.full(2, 0.1))


def test_restarts_resume_on_two_workers_to_the_serial_run_and_replay(runner, short_trace,
                                                                     tmp_path):
    """Through the command: two legs on two workers end where one serial leg does, the best
    climb's parent is the artefact's best and replays to its stored fitness, and every
    entry (each climb's start among them) replays with --accepted."""
    options = ["--seed", "1", "--climb-length", "6", "--restart-after", "3"]
    legs, serial, _, summary = legs_and_serial(runner, short_trace, tmp_path, options, 8, 20)
    assert same_run(legs, serial)
    record = read_evolution(serial)
    climbs = record.state.history_climb
    assert summary["climbs"] == climbs[-1] + 1 >= 3, "the test needs restarts"
    assert summary["best_index"] == record.state.best().index
    best = json.loads(runner.invoke(app, ["replay", str(serial), "--json", "-q"]).stdout)
    assert best["fitness"] == best["stored_fitness"] == summary["best_fitness"]
    every_entry_replays(runner, serial, len(climbs))
    line = one_error_line(runner.invoke(app, evolve_args(short_trace, tmp_path / "x.h5",
                                                         "--evaluations", "2", "--compare",
                                                         "paired", "--climb-length", "3")))
    assert "restarts" in line and not (tmp_path / "x.h5").exists()


def test_restarts_with_the_parent_replayed_resume_to_the_serial_run_and_replay(runner,
                                                                              short_trace,
                                                                              tmp_path):
    """--compare mean with restarts: the checkpoint keeps an ended climb's parent with the
    mean of its replays and the parent under way's replays (seed 2 stops its first leg with
    them at 2 and 3), and a run resumed from it on two workers ends where one serial leg
    does; every entry replays."""
    options = ["--seed", "2", "--compare", "mean", "--climb-length", "4"]
    legs, serial = tmp_path / "legs.h5", tmp_path / "serial.h5"
    summaries = []
    for out, budget, more in ((legs, 6, ["--workers", "2"]),
                              (legs, 14, ["--workers", "2", "--resume"]),
                              (serial, 14, ["--workers", "1"])):
        result = runner.invoke(app, evolve_args(short_trace, out, "--evaluations", str(budget),
                                                *options, *more))
        assert result.exit_code == 0, result.output
        summaries.append(json.loads(result.stdout))
        if budget == 6:
            checkpoint = read_evolution(legs).state
            assert (checkpoint.champion_samples, checkpoint.parent_samples) == (2, 3)
            assert checkpoint.champion_score != checkpoint.history_score[checkpoint.champion_at]
    assert same_run(legs, serial)
    state = read_evolution(serial).state
    assert summaries[2]["climbs"] == state.history_climb[-1] + 1 >= 3, "the test needs restarts"
    assert summaries[2]["best_index"] == state.best().index
    every_entry_replays(runner, serial, len(state.history_climb))
