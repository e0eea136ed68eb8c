"""Several partners: trace sets, evolution against all of them, a robot played on a set."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from anc_cli.cli import app
from anc_cli.config import WorldConfig
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.fitness import Evaluation, pool_score, pooled
from anc_cli.seeding import run_stream
from anc_cli.sim.bots import BotHabits, record_bot
from anc_cli.sim.game import LOST, WON
from anc_cli.stages.partners import play_set
from anc_cli.stages.replay import evolved_robot
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import read_artefact
from anc_cli.store.trace import read_trace, write_trace

ROOT = Path(__file__).parent.parent
GOLDEN = ROOT / "tests" / "golden"


def cut(trace, after_release: int = 180):
    end = trace.release_tick + after_release
    return dataclasses.replace(trace, move=trace.move[:end], bend=trace.bend[:end])


@pytest.fixture(scope="module")
def partners(tmp_path_factory) -> Path:
    """A folder of two quick partners: the shipped low trace and a wide-habit bot, each cut
    to 3 s after its release."""
    folder = tmp_path_factory.mktemp("partners")
    write_trace(folder / "a-low.h5", cut(read_trace(ROOT / "traces" / "low.h5")), seed=1)
    bot, _ = record_bot("low", WorldConfig(), 101, 12, spread="wide")
    write_trace(folder / "b-bot.h5", cut(bot), seed=101)
    return folder


def evolve(runner, traces: list[Path], out: Path, *extra: str):
    args = ["evolve", "--weights-dir", str(GOLDEN), "--out", str(out), "--quiet", "--json",
            *extra]
    for trace in traces:
        args += ["--trace", str(trace)]
    return runner.invoke(app, args)


def one_error_line(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


# ------------------------------------------------------------------ streams and scores
def test_partner_zero_plays_the_first_releases_stream_and_the_others_their_own():
    first = run_stream(5, "noise", 7).random(4)
    assert np.array_equal(run_stream(5, "noise", 7, 0).random(4), first)
    others = [run_stream(5, "noise", 7, k).random(4) for k in (1, 2)]
    assert not any(np.array_equal(o, first) for o in others)
    assert not np.array_equal(*others)
    assert not np.array_equal(run_stream(5, "noise", 8, 1).random(4), others[0])
    with pytest.raises(ValueError, match="partner"):
        run_stream(5, "noise", 7, -1)


def game(rise: float, outcome: str | None = None, wave: float = 0.0) -> Evaluation:
    return Evaluation(index=3, fitness=max(rise, 0.0), outcome=outcome, ticks=10, rise=rise,
                      wave_activity=wave)


def test_a_pool_scores_the_mean_the_worst_or_the_lower_quartile_of_its_games():
    scores = [0.4, -0.1, 0.2, 0.3]
    assert pool_score(scores, "mean") == pytest.approx(0.2)
    assert pool_score(scores, "min") == -0.1
    assert pool_score(scores, "q25") == pytest.approx(0.125)  # between -0.1 and 0.2
    with pytest.raises(ValueError, match="pool score"):
        pool_score(scores, "max")
    with pytest.raises(ValueError, match="pool_score"):
        EvolveConfig(pool_score="median")


def test_pooled_games_average_and_keep_each_game():
    one = game(0.1, WON)
    assert pooled([one]) is one  # a run against one trace is the run it always was
    games = [game(0.4, WON, 0.2), game(-0.2, LOST, 0.1), game(0.1, None, 0.0)]
    pool = pooled(games)
    assert pool.games == tuple(games) and pool.outcome is None and pool.ticks == 30
    assert pool.rise == pytest.approx(0.1) and pool.wave_activity == pytest.approx(0.1)
    assert pool.score(EvolveConfig()) == pytest.approx(0.1)
    assert pool.score(EvolveConfig(pool_score="min")) == -0.2
    assert pooled([game(0.4, WON), game(0.5, WON)]).outcome == WON


# ------------------------------------------------------------------ evolution
@pytest.fixture(scope="module")
def two_partner_run(partners, tmp_path_factory) -> Path:
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("runs") / "serial.h5"
    result = evolve(CliRunner(), [partners], out, "--evaluations", "6", "--workers", "1",
                    "--children", "2", "--w3-mutation-size", "1.0")
    assert result.exit_code == 0, result.output
    return out


def test_a_run_against_a_folder_keeps_every_partners_game(two_partner_run, partners):
    record = read_evolution(two_partner_run)
    assert [Path(r.path).name for r in record.inputs if r.kind == "trace"] == ["a-low.h5",
                                                                               "b-bot.h5"]
    artefact = read_artefact(two_partner_run)
    accepted = len(record.state.history_evaluation)
    assert artefact["history/game_outcome"].shape == (accepted, 2)
    assert artefact["history/game_score"].shape == (accepted, 2)
    summary = record.summary
    assert summary["partners"] == 2 and len(summary["traces"]) == 2
    for row, score in zip(artefact["history/game_score"], record.state.history_score,
                          strict=True):
        assert np.mean(row) == pytest.approx(score)


def test_every_partners_game_replays_to_its_stored_score(two_partner_run, partners):
    record = read_evolution(two_partner_run)
    games = record.state.history_games[-1]
    for k, trace in enumerate(sorted(partners.glob("*.h5"))):
        robot = evolved_robot(two_partner_run, trace)
        replayed = robot.evaluation()
        assert robot.partner == k and robot.stored_fitness is None
        assert (replayed.outcome or "", replayed.score(record.evolve)) == games[k]


def test_two_workers_give_the_serial_run_against_two_partners(runner, two_partner_run,
                                                               partners, tmp_path):
    pooled_run = tmp_path / "pool.h5"
    result = evolve(runner, [partners], pooled_run, "--evaluations", "6", "--workers", "2",
                    "--children", "2", "--w3-mutation-size", "1.0")
    assert result.exit_code == 0, result.output
    first, second = read_artefact(two_partner_run), read_artefact(pooled_run)
    assert sorted(first.datasets) == sorted(second.datasets)
    assert all(np.array_equal(first[k], second[k]) for k in first.datasets)
    for key in ("evaluations", "accepted", "best_index", "best_score", "best_fitness"):
        assert first.meta[key] == second.meta[key]


def test_resume_against_another_set_of_partners_is_refused(runner, two_partner_run,
                                                           partners, tmp_path):
    copy = tmp_path / "run.h5"
    copy.write_bytes(two_partner_run.read_bytes())
    result = evolve(runner, [partners / "a-low.h5"], copy, "--evaluations", "8",
                    "--children", "2", "--w3-mutation-size", "1.0", "--resume")
    assert "a-low.h5, b-bot.h5" in one_error_line(result)
    assert copy.read_bytes() == two_partner_run.read_bytes()


def test_bad_sets_of_partners_are_one_line(runner, partners, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    out = tmp_path / "run.h5"
    assert "no .h5 traces" in one_error_line(evolve(runner, [empty], out, "--evaluations", "2"))
    twice = evolve(runner, [partners / "a-low.h5", partners / "a-low.h5"], out,
                   "--evaluations", "2")
    assert "given twice" in one_error_line(twice)
    copy = tmp_path / "copy.h5"
    copy.write_bytes((partners / "a-low.h5").read_bytes())
    assert "given twice" in one_error_line(
        evolve(runner, [partners / "a-low.h5", copy], out, "--evaluations", "2"))
    other = read_trace(partners / "b-bot.h5")
    other = dataclasses.replace(other, world=dataclasses.replace(other.world, gravity=5.0))
    odd = write_trace(tmp_path / "odd.h5", other, seed=1)
    mixed = evolve(runner, [partners / "a-low.h5", odd], out, "--evaluations", "2")
    assert "another world config" in one_error_line(mixed)
    assert not out.exists()


# ------------------------------------------------------------------ a robot on a set
def test_replay_on_a_set_gives_each_traces_outcome_and_the_win_rate(runner, two_partner_run,
                                                                    partners):
    result = runner.invoke(app, ["replay", str(two_partner_run), "--trace", str(partners),
                                 "--draws", "1", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)  # the progress bar went to stderr
    assert summary["traces"] == 2 and len(summary["games"]) == 2
    assert summary["wins"] == sum(g["outcome"] == WON for g in summary["games"])
    assert summary["win_rate"] == summary["wins"] / 2 and summary["fresh_draws"] == 1
    stored = [o for o, _ in read_evolution(two_partner_run).state.history_games[-1]]
    assert [g["outcome"] for g in summary["games"]] == stored  # the run's own games, exactly
    table = runner.invoke(app, ["replay", "--baseline", "wave", "--trace", str(partners)])
    assert table.exit_code == 0 and "won" in table.output and "b-bot.h5" in table.output
    assert f"in{partners}" in "".join(table.output.split())  # the folder, named once
    refused = runner.invoke(app, ["replay", str(two_partner_run), "--trace", str(partners),
                                  "--gif", "x.gif"])
    assert "against a set of traces" in one_error_line(refused)


def test_a_set_replay_of_an_accepted_chromosome_plays_its_stored_games(runner, two_partner_run,
                                                                       partners):
    """``--accepted k`` against the run's own partners gives the k-th accepted chromosome's
    games as the run scored them (the initial one's too); a baseline has none to choose."""
    history = read_evolution(two_partner_run).state.history_games
    for k in (0, len(history) - 1):
        result = runner.invoke(app, ["replay", str(two_partner_run), "--trace", str(partners),
                                     "--accepted", str(k), "--json"])
        assert result.exit_code == 0, result.output
        summary = json.loads(result.stdout)
        assert summary["accepted"] == k
        assert [g["outcome"] for g in summary["games"]] == [o for o, _ in history[k]]
    refused = runner.invoke(app, ["replay", "--baseline", "wave", "--trace", str(partners),
                                  "--accepted", "1"])
    assert "--accepted is for an evolution artefact" in one_error_line(refused)


def test_a_set_replay_is_written_as_a_partners_artefact(runner, partners, tmp_path):
    from anc_cli.store.partners import read_partners

    out = tmp_path / "wave-on-partners.h5"
    result = runner.invoke(app, ["replay", "--baseline", "wave", "--trace", str(partners),
                                 "--out", str(out), "--quiet", "--json"])
    assert result.exit_code == 0, result.output
    back, printed = read_partners(out), json.loads(result.stdout)
    assert back["wins"] == printed["wins"] and back["controller"] == "wave"
    assert back["outcomes"] == [g["outcome"] for g in printed["games"]]
    assert [Path(p).name for p in back["traces_played"]] == ["a-low.h5", "b-bot.h5"]
    info = runner.invoke(app, ["info", str(out), "--json"])
    assert info.exit_code == 0 and json.loads(info.stdout)["kind"] == "partners"


# ------------------------------------------------------------------ the bots
def test_narrow_habits_still_make_the_shipped_traces():
    for name in ("low", "high"):
        shipped = read_trace(ROOT / "traces" / f"{name}.h5")
        again, _ = record_bot(name, WorldConfig(), 1, shipped.seconds)
        assert np.array_equal(again.move, shipped.move)
        assert np.array_equal(again.bend, shipped.bend)
        assert again.release_tick == shipped.release_tick


def test_wide_habits_span_a_persons_spread():
    cfg = WorldConfig()
    habits = [BotHabits.draw(np.random.default_rng(s), cfg, "wide") for s in range(300)]
    squeezes = [h.squeeze_m for h in habits]
    settles = [h.settle_s for h in habits]
    assert min(squeezes) < 0.015 and max(squeezes) > 0.055
    assert min(settles) < 0.4 and max(settles) > 2.8
    assert max(h.bulge_pause_s for h in habits) > 0.7
    assert min(h.bulge_hold_s for h in habits) < 0.6 and max(h.bulge_hold_s for h in habits) > 2.9
    with pytest.raises(ValueError, match="habits"):
        BotHabits.draw(np.random.default_rng(0), cfg, "odd")


def test_a_wide_high_bot_waits_before_its_first_bulge_and_holds_the_key_in_bursts():
    cfg = WorldConfig()
    trace, _ = record_bot("high", cfg, 203, 20, spread="wide")
    habits = BotHabits.draw(np.random.default_rng(203), cfg, "wide")
    after = trace.bend[trace.release_tick:]
    first = int(np.argmax(after != 0))
    assert first == pytest.approx(habits.bulge_delay_s / cfg.control_dt, abs=1)
    pressed = (after[first:] != 0).astype(int)
    let_go = np.flatnonzero(np.diff(pressed) == -1)
    assert len(let_go) >= 3 and trace.producer == "bot:high:wide"
    assert let_go[0] + 1 == pytest.approx(habits.bulge_hold_s / cfg.control_dt, abs=1)
    narrow, _ = record_bot("high", cfg, 203, 20)
    assert (narrow.bend[narrow.release_tick + 1:] == 1).all()  # the first release: held on


def test_a_busy_bot_is_its_wide_self_with_a_busy_persons_bulges():
    """busy draws what wide draws, in its order, but holds the bend key 1.5-3 s and lets go
    at most 0.2 s: the same seed's squeeze, waits and release, other bulges."""
    cfg = WorldConfig()
    for seed in range(200):
        wide, busy = (BotHabits.draw(np.random.default_rng(seed), cfg, spread)
                      for spread in ("wide", "busy"))
        assert dataclasses.replace(busy, bulge_hold_s=wide.bulge_hold_s,
                                   bulge_pause_s=wide.bulge_pause_s) == wide
        assert 1.5 <= busy.bulge_hold_s <= 3.0 and 0.0 <= busy.bulge_pause_s <= 0.2
    wide, _ = record_bot("high", cfg, 206, 20, spread="wide")
    busy, _ = record_bot("high", cfg, 206, 20, spread="busy")
    assert busy.producer == "bot:high:busy" and busy.release_tick == wide.release_tick
    assert np.array_equal(busy.move[:busy.release_tick], wide.move[:wide.release_tick])
    assert (busy.bend != 0).sum() > (wide.bend != 0).sum()  # the key held down longer


@pytest.mark.parametrize(("spread", "won"), [("wide", 3), ("busy", 8)])
def test_busy_partners_lift_the_ball_themselves(spread, won):
    """The paper's busy human does the work: beside a robot that stands straight, the 8 busy
    bots of traces/high/train (seeds 201-208) lift the ball out in 20 s, where the same
    seeds' wide bots lift 3 (their bulges pause, and the ball falls back)."""
    cfg = WorldConfig()
    outcomes = [record_bot("high", cfg, seed, 20, spread=spread)[1].outcome
                for seed in range(201, 209)]
    assert outcomes.count(WON) == won


HABITS = {"low": "wide", "high": "busy"}  # the bots of traces/<experiment>/ (make traces)


@pytest.mark.parametrize("experiment", ["low", "high"])
def test_the_shipped_partner_sets(experiment):
    """Training: 8 bots and 4 games played through the recorder; held out: 16 bots and 4
    games by hand; one world; no trace in both sets; every release in a person's range."""
    folder = ROOT / "traces" / experiment
    train = {p.name: read_trace(p) for p in sorted((folder / "train").glob("*.h5"))}
    held = {p.name: read_trace(p) for p in sorted((folder / "held-out").glob("*.h5"))}
    assert len(train) == 12 and len(held) == 20
    for traces, bots in ((train, 8), (held, 16)):
        assert [t.producer for t in traces.values()].count("human") == len(traces) - bots
        assert {t.producer for t in traces.values()} == {f"bot:{experiment}:{HABITS[experiment]}",
                                                         "human"}
        assert all(name.startswith("hand-") == (t.producer == "human")
                   for name, t in traces.items())
    everyone = [*train.values(), *held.values()]
    assert {t.world for t in everyone} == {WorldConfig()}
    keys = {(t.move.tobytes(), t.bend.tobytes()) for t in train.values()}
    assert not keys & {(t.move.tobytes(), t.bend.tobytes()) for t in held.values()}
    assert all(100 <= t.release_tick <= 400 for t in everyone)


def test_the_busy_games_by_hand_lift_the_ball_themselves():
    """As the busy bots do (above), every busy game played by hand, training and held out,
    lifts the ball out beside a robot that stands straight: a busy partner does the work."""
    hands = sorted((ROOT / "traces" / "high").glob("*/hand-*.h5"))
    assert len(hands) == 8
    assert play_set(hands, baseline="straight")["wins"] == 8
