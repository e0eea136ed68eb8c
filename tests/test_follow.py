"""Following: a mutant whose commands are its parent's replay's at every tick plays the
replay's game, and is checked against a recording of it, not played (anc_cli.evolve.follow).
Exact: a followed mutant's evaluation is the one its own game gives, a watch sees its ticks as
it sees them played, and a run is the same with following and without."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from anc_cli.evolve.climber import ClimbState, HillClimber
from anc_cli.evolve.driver import Evaluator, run
from anc_cli.evolve.fitness import evaluate
from anc_cli.evolve.follow import follow, record_game
from anc_cli.evolve.race import game_ceiling
from anc_cli.evolve.stop import StopRule
from anc_cli.evolve.worker import GameWatch, RacedOutGame, play_candidate
from anc_cli.stages.evolve import layout_of
from tests.test_race import (
    ALONE_MEAN,
    ALONE_PAIRED,
    ALONE_TIMED,
    lifter,
    same_state,
    stander,
    three_partners,
)

GENERATIONS = 6


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """The race tests' first partner alone (a low training bot cut to 6.7 s after its
    release), with the partner robots' wiring."""
    problem = three_partners(tmp_path_factory.mktemp("follow"))
    return dataclasses.replace(problem, traces=problem.traces[:1])


def generations(alone, cfg, genes: np.ndarray, count: int = GENERATIONS):
    """The first ``count`` generations a climber from ``genes`` asks, as if it kept its parent:
    each (mutant, the parent replayed with the mutant's noise)."""
    state = ClimbState.start(genes, evaluate(alone, genes, 0), cfg)
    layout = layout_of(alone)
    climber = HillClimber(cfg, state, 3, cfg.widths(layout), cfg.grows(layout))
    for ahead in range(count):
        mutant, replay = climber.ask(ahead)
        assert replay.parent and mutant.noise == replay.noise
        yield mutant, replay


def agree(a, b) -> bool:
    """Whether two recordings sent the same commands at every tick."""
    return len(a.commands) == len(b.commands) and all(
        np.array_equal(x, y) for x, y in zip(a.commands, b.commands, strict=True))


@pytest.mark.parametrize("parent", ["stander", "lifter"])
def test_a_mutant_follows_the_replay_exactly_where_its_commands_agree(alone, parent):
    """Beside the standing robot (it never bends) every mutant's commands are the parent's,
    and it follows its replay to the end; beside the lifter most mutants bend otherwise and
    are played. Either way a followed mutant's evaluation is its own game's, to the bit, and
    one that is not followed sent other commands at some tick of its own game."""
    genes = {"stander": stander, "lifter": lifter}[parent](alone)
    followed = 0
    for mutant, replay in generations(alone, ALONE_MEAN, genes):
        recording = record_game(alone, replay)
        assert recording.evaluation == play_candidate(alone, replay, 0)
        played = play_candidate(alone, mutant, 0)
        result = follow(alone, mutant, recording)
        assert (result is not None) == agree(record_game(alone, mutant), recording)
        if result is not None:
            assert result == played
            followed += 1
    if parent == "stander":
        assert followed == GENERATIONS
    else:
        assert followed < GENERATIONS, "the test needs mutants that are played"


def test_a_watch_sees_a_followed_game_as_it_sees_it_played(alone):
    """The ticks a watch is shown (the tick, the release, the commands) are the played game's,
    and a race within the game stops a followed mutant where it stops it played: here by the
    clock's price of the time played, 2 s after the release."""
    mutant, replay = next(generations(alone, ALONE_TIMED, stander(alone)))
    recording = record_game(alone, replay)
    seen: dict[str, list] = {"played": [], "followed": []}

    def watcher(name):
        def watch(world, outputs, action):
            seen[name].append((world.tick, world.released, world.release_tick,
                               tuple(outputs.tolist()), action))
        return watch

    play_candidate(alone, mutant, 0, watcher("played"))
    assert follow(alone, mutant, recording, watcher("followed")) is not None
    assert seen["followed"] == seen["played"] and len(seen["played"]) == len(recording.commands)
    ceiling = game_ceiling(alone, ALONE_TIMED)
    bar = ceiling.at(0.0, played_s=2.0)  # what a game that has played 2 s can still reach
    stopped = []
    for play in (lambda watch: play_candidate(alone, mutant, 0, watch),
                 lambda watch: follow(alone, mutant, recording, watch)):
        with pytest.raises(RacedOutGame) as out:
            play(GameWatch(ceiling, lambda: bar))
        stopped.append(out.value.ticks)
    assert stopped[0] == stopped[1] > alone.trace.release_tick
    assert (stopped[0] - alone.trace.release_tick) * ceiling.dt == pytest.approx(2.0, abs=0.05)


def test_a_followed_mutant_must_share_the_replays_noise(alone):
    mutant, replay = next(generations(alone, ALONE_MEAN, stander(alone)))
    recording = record_game(alone, replay)
    with pytest.raises(ValueError, match="cannot follow"):
        follow(alone, dataclasses.replace(mutant, noise=mutant.noise + 1), recording)


def climbed(alone, cfg, genes: np.ndarray, workers: int, following: bool,
            evaluations: int = 8) -> tuple[ClimbState, int]:
    """A short raced run from ``genes``: its state, and the mutants it followed."""
    state = ClimbState.start(genes, evaluate(alone, genes, 0), cfg)
    layout = layout_of(alone)
    climber = HillClimber(cfg, state, 3, cfg.widths(layout), cfg.grows(layout))
    with Evaluator(alone, workers, follow=following) as evaluator:
        run(climber, evaluator, StopRule(evaluations=evaluations))
    return climber.state, evaluator.followed


@pytest.mark.parametrize("cfg", [ALONE_MEAN, ALONE_PAIRED, ALONE_TIMED],
                         ids=["mean", "paired", "clock"])
@pytest.mark.parametrize("parent", ["stander", "lifter"])
def test_a_run_that_follows_its_replays_is_the_run(alone, cfg, parent):
    """Serial, with following and without, and on two workers (which play every mutant): the
    same run, to the bit. From the standing robot every mutant was followed; the lifter's
    mutants bend otherwise than it does, and are played."""
    genes = {"stander": stander, "lifter": lifter}[parent](alone)
    plain, none = climbed(alone, cfg, genes, 1, following=False)
    followed_run, followed = climbed(alone, cfg, genes, 1, following=True)
    same_state(followed_run, plain)
    assert none == 0
    assert followed == (plain.evaluations if parent == "stander" else 0)
    same_state(climbed(alone, cfg, genes, 2, following=True)[0], plain)
