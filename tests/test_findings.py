"""The report's verdicts, each asserted True, False and None (not measured), on synthetic
replays whose figures are computed here by hand: moving a threshold (2/3 -> 0.9, the 60-80 %
band's edges) fails a test."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from anc_cli.brain.controller import DEFAULT, MODULES, WAVE
from anc_cli.config import WorldConfig
from anc_cli.report.collect import Collection, Trajectory
from anc_cli.report.findings import findings
from anc_cli.stages.analysis import behaviour_figures
from anc_cli.store.format import Artefact, InputRef

CFG = WorldConfig()
TICKS, RELEASE = 200, 40


def replay(trace: str, *, bend: float = 0.25, state: int = WAVE, touching: bool = True,
           intrinsic: float = 0.7, rise: float = 0.5, won: bool = True, ball: bool = True,
           lean: float = 0.0) -> Trajectory:
    """An evolved robot's replay of ``TICKS`` ticks: every muscle at 0.5 + ``bend`` (so the
    wave activity is ``bend`` exactly), the 5-flop in ``state`` throughout, the ball touching
    (p = 1) or not, module activity in the ratio ``intrinsic`` : 1 - ``intrinsic`` (a third
    for each intrinsic module, half for each stimulus one), the body leaning by ``lean`` rad."""
    n = CFG.n_joints
    arrays = {"robot/outputs": np.full((TICKS, n), 0.5 + bend),
              "controller/behaviour": np.full(TICKS, state, dtype=np.int8),
              "controller/presence": np.full(TICKS, 1.0 if touching else 0.0),
              "robot/poses": _standing(lean)}
    shares = {"flop5": intrinsic / 3, "flop3": intrinsic / 3, "timing": intrinsic / 3,
              "presence": (1 - intrinsic) / 2, "position": (1 - intrinsic) / 2, "wave": 5.0}
    for module in MODULES:
        arrays[f"controller/activity/{module}"] = np.full(TICKS, shares[module])
    summary = {"outcome": "won" if won else None, "won": won, "rise_m": rise, "ticks": TICKS,
               "release_tick": RELEASE}
    artefact = Artefact(path=Path(f"replay-{trace}.h5"), kind="trajectory", schema=1,
                        anc_version="test", created_utc="", seed=0,
                        config={"world": CFG.to_dict(), "controller": "anc", "ball": ball},
                        inputs=[InputRef("trace", f"traces/{trace}.h5", "0")],
                        summary=summary, datasets=arrays)
    return Trajectory(artefact, trace, "anc", with_ball=ball)


def _standing(lean: float) -> np.ndarray:
    """Poses (TICKS, n, 3) of a straight robot tilted by ``lean`` at its base."""
    n, h = CFG.n_joints, CFG.segment_length
    along = (np.arange(n) + 0.5) * h
    one = np.stack([-np.sin(lean) * along, np.cos(lean) * along, np.full(n, lean)], axis=1)
    return np.repeat(one[None], TICKS, axis=0)


def run(trace: str, initial_won: bool = False, weight: float | None = None) -> Artefact:
    controller = {"initiator_gene": weight is not None, "ball_weight": 0.2}
    best = np.zeros(193 if weight is not None else 192)
    if weight is not None:
        best[-1] = weight
    return Artefact(path=Path(f"evolved-{trace}.h5"), kind="evolution", schema=1,
                    anc_version="test", created_utc="", seed=0,
                    config={"controller": controller, "evolve": {}},
                    inputs=[], summary={"initial_won": initial_won, "first_win_evaluation": 3,
                                        "trace": f"traces/{trace}.h5"},
                    datasets={"best": best})


def test_the_hand_made_figures_are_what_the_analysis_measures():
    figures = behaviour_figures(replay("low", bend=0.3, intrinsic=0.65).arrays, RELEASE)
    assert figures["wave_activity"] == pytest.approx(0.3, abs=1e-12)
    assert figures["wave_share"] == 1.0
    assert figures["intrinsic_share"] == pytest.approx(0.65, abs=1e-12)


def _findings(*replays, runs=None):
    found = Collection(Path("."), evolutions=runs or {})
    for r in replays:
        found.replays.setdefault(r.trace, []).append(r)
    return findings(found)


def _holds(found, words: str) -> bool | None:
    matches = [f.holds for f in found if words in f.claim]
    assert len(matches) == 1, words
    return matches[0]


LESS = "markedly less wave"
FEWER = "markedly fewer ticks in state 3"


@pytest.mark.parametrize("high_bend, holds", [(0.10, True), (0.19, True), (0.21, False),
                                              (0.27, False)])
def test_markedly_less_wave_is_at_most_two_thirds(high_bend, holds):
    """Against a low robot's 0.30: 0.19 is 0.63 (holds); 0.21 is 0.70 and 0.27 is 0.90 (a bar
    moved to 0.9 would pass them)."""
    found = _findings(replay("low", bend=0.30), replay("high", bend=high_bend))
    assert _holds(found, LESS) is holds


def test_less_wave_when_the_low_robot_is_straight_is_not_less():
    """The zero divisor: nothing is markedly less than a robot that does not bend."""
    found = _findings(replay("low", bend=0.0), replay("high", bend=0.0))
    assert _holds(found, LESS) is False


def test_fewer_wave_ticks_compares_the_state_3_shares():
    assert _holds(_findings(replay("low"), replay("high", state=DEFAULT)), FEWER) is True
    assert _holds(_findings(replay("low"), replay("high")), FEWER) is False


@pytest.mark.parametrize("share, holds", [(0.605, True), (0.70, True), (0.795, True),
                                          (0.55, False), (0.59, False), (0.81, False),
                                          (0.95, False)])
def test_dark_energy_is_the_60_to_80_percent_band(share, holds):
    found = _findings(replay("low", intrinsic=share), replay("high", intrinsic=0.7))
    assert _holds(found, "Dark energy") is holds


def test_lifts_out_needs_a_win_where_the_initial_robot_lost():
    won = _findings(replay("low"), runs={"low": run("low", initial_won=False)})
    assert _holds(won, "lifts the ball out") is True
    lost = _findings(replay("low", won=False, rise=-0.2), runs={"low": run("low")})
    assert _holds(lost, "lifts the ball out") is False
    easy = _findings(replay("low"), runs={"low": run("low", initial_won=True)})
    assert _holds(easy, "lifts the ball out") is False


def test_the_ball_still_rises_on_the_busy_trace():
    assert _holds(_findings(replay("high", rise=0.4)), "still rises") is True
    assert _holds(_findings(replay("high", rise=-0.1, won=False)), "still rises") is False


def test_the_default_mode_holds_with_no_ball_and_an_upright_robot():
    upright = replay("low", state=DEFAULT, touching=False, ball=False)
    assert _holds(_findings(replay("low"), upright), "default state 1") is True
    leaning = replay("low", state=DEFAULT, touching=False, ball=False, lean=0.3)
    assert _holds(_findings(replay("low"), leaning), "default state 1") is False
    busy = replay("low", state=WAVE, touching=False, ball=False)
    found = _findings(replay("low"), busy)
    assert _holds(found, "default state 1") is False
    json.dumps([dataclasses.asdict(f) for f in found])  # what anc report --json writes


def test_the_ball_starts_the_wave_on_the_robots_that_keep_the_wiring():
    assert _holds(_findings(replay("low"), replay("high")), "state 3 (the wave) wins") is True
    still = replay("high", state=DEFAULT)
    assert _holds(_findings(replay("low", state=DEFAULT), still), "state 3 (the wave)") is False
    # a busy-trace robot that evolved its initiator off is shown, not judged
    runs = {"high": run("high", weight=0.001)}
    assert _holds(_findings(replay("low"), still, runs=runs), "state 3 (the wave)") is True


def test_nothing_is_judged_without_its_replays():
    for holds in (f.holds for f in _findings()):
        assert holds is None
    found = _findings(replay("low"))
    for words in (LESS, FEWER, "still rises"):
        assert _holds(found, words) is None
    assert _holds(_findings(replay("high")), "lifts the ball out") is None


def played(experiment: str, waves: list[float], robot: str | None = None,
           folder: str = "held-out") -> Artefact:
    """A partners artefact: ``robot`` (default ``evolved-<experiment>-partners``) on the
    traces of ``<experiment>/<folder>``, one game a wave activity, every game won."""
    robot = robot or f"evolved-{experiment}-partners"
    traces = [f"traces/{experiment}/{folder}/bot-{k}.h5" for k in range(len(waves))]
    return Artefact(path=Path(f"partners-{experiment}-{folder}-{robot}.h5"), kind="partners",
                    schema=1, anc_version="test", created_utc="", seed=0, config={},
                    inputs=[], summary={"artefact": f"artefacts/{robot}.h5",
                                        "wins": len(waves), "traces": len(waves)},
                    datasets={"games/trace": np.array(traces),
                              "games/wave_activity": np.array(waves, dtype=float)})


ON_PARTNERS = "busy partners waves markedly less on its held-out partners"


@pytest.mark.parametrize("high_waves, holds", [([0.0, 0.0], True), ([0.10, 0.18], True),
                                               ([0.16, 0.18], False), ([0.24, 0.25], False)])
def test_experiment_1_on_partners_is_judged_on_the_held_out_games(high_waves, holds):
    """The busy partners' robot against the passive partners' (mean 0.25 over its held-out
    games): 0 and 0.14 (0.56 of it) hold, 0.17 (0.68) and 0.245 do not. Only the partner-pool
    robots on the held-out sets count: the single-trace robots and the training sets do not."""
    found = Collection(Path("."))
    found.partners += [played("low", [0.20, 0.30]), played("high", high_waves),
                       played("high", [0.0], robot="evolved-high"),
                       played("low", [0.0], folder="train")]
    verdict = _holds(findings(found), ON_PARTNERS)
    assert verdict is bool(np.mean(high_waves) <= 2 / 3 * 0.25) and verdict is holds


def test_experiment_1_on_partners_needs_both_partner_robots():
    found = Collection(Path("."))
    found.partners.append(played("high", [0.0]))
    assert _holds(findings(found), ON_PARTNERS) is None
