"""The numbers of each experiment, and the paper's findings (section 8) set against them.

Every figure comes from the artefacts (:mod:`anc_cli.report.collect`); a finding whose artefacts
are missing is reported as not measured rather than guessed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from anc_cli.brain.controller import DEFAULT
from anc_cli.report.collect import (
    EXPERIMENTS,
    Collection,
    default_share_without_ball,
    lowest_top,
    run_ball_weight,
    state_shares,
    wave_share_touching,
)
from anc_cli.report.generalisation import games_set, robot_name
from anc_cli.store.format import Artefact

MARKEDLY_LESS = 2 / 3  # "markedly less wave": at most this fraction of the low robot's
INTRINSIC_RANGE = (0.6, 0.8)  # the paper's "dark energy" share
MIN_TICKS = 60  # fewer no-ball ticks than this (1 s) measure nothing
UPRIGHT = 0.97  # "stays upright": the robot's top never below this share of its height


@dataclass(frozen=True)
class Finding:
    claim: str  # what the paper found
    measured: str  # what this folder shows
    holds: bool | None  # None: not measured here

    def __post_init__(self) -> None:
        # a verdict computed from numpy figures is a numpy bool, which JSON cannot write
        if self.holds is not None:
            object.__setattr__(self, "holds", bool(self.holds))


def experiment_rows(found: Collection) -> list[dict[str, Any]]:
    """One row per experiment: the run's counts and the evolved robot's replay figures."""
    rows = []
    for trace in found.experiments:
        row: dict[str, Any] = {"experiment": EXPERIMENTS.get(trace, trace), "trace": trace}
        run = found.evolutions.get(trace)
        if run is not None:
            s = run.summary
            row.update(evaluations=s.get("evaluations"), accepted=s.get("accepted"),
                       best_fitness=s.get("best_fitness"),
                       first_win_evaluation=s.get("first_win_evaluation"),
                       initial_won=s.get("initial_won"), seconds=s.get("seconds"),
                       effort_cost=float(run.config.get("evolve", {}).get("effort_cost", 0.0)),
                       genes=int(run["best"].size), ball_weight=run_ball_weight(run)[0])
        replay = found.evolved_replay(trace)
        if replay is not None:
            f = replay.figures
            row.update(outcome=f.get("outcome") or "time up", rise_m=f.get("rise_m"),
                       ticks=f.get("ticks"), wave_activity=f.get("wave_activity"),
                       wave_share=f.get("wave_share"), intrinsic_share=f.get("intrinsic_share"))
            if f.get("fresh_draws"):
                row["fresh_wins"] = f"{f['fresh_wins']}/{f['fresh_draws']}"
        for base in found.replays.get(trace, []):
            if base.controller != "anc":
                row[f"{base.controller}_outcome"] = base.artefact.summary.get("outcome") or \
                    "time up"
        rows.append(row)
    return rows


def findings(found: Collection) -> list[Finding]:
    """The paper's findings, each with what this folder measured."""
    low, high = found.evolved_replay("low"), found.evolved_replay("high")
    run_low = found.evolutions.get("low")
    idle = [r for t in found.experiments
            if (r := found.evolved_replay(t, with_ball=False)) is not None]
    evolved = {t: run_ball_weight(run) for t, run in found.evolutions.items()}
    return [_lifts_out(low, run_low), _high_rises(high), _less_wave(low, high),
            _fewer_wave_ticks(low, high, evolved.get("high")),
            _default_mode(idle, [r for r in (low, high) if r is not None]),
            _ball_starts_wave(low, high, evolved), _dark_energy(low, high),
            _less_wave_on_partners(found)]


def _lifts_out(low, run_low) -> Finding:
    claim = "Low-activity human: the evolved robot lifts the ball out (the initial one cannot)"
    if low is None:
        return Finding(claim, "no replay of the low-trace robot", None)
    f = low.figures
    initial = run_low.summary.get("initial_won") if run_low is not None else None
    first = run_low.summary.get("first_win_evaluation") if run_low is not None else None
    text = (f"{f.get('outcome') or 'time up'} after {f['ticks']} ticks, rise {f['rise_m']:.2f} m;"
            f" initial robot won: {initial}; first win at evaluation {first}")
    if f.get("fresh_draws"):
        text += f"; wins {f['fresh_wins']} of {f['fresh_draws']} fresh noise draws"
    return Finding(claim, text, bool(f.get("won")) and initial is False)


def _high_rises(high) -> Finding:
    claim = "High-activity human: the ball still rises"
    if high is None:
        return Finding(claim, "no replay of the high-trace robot", None)
    f = high.figures
    return Finding(claim, f"{f.get('outcome') or 'time up'}, rise {f['rise_m']:.2f} m",
                   f["rise_m"] > 0)


def _markedly_less(claim: str, figure: str, low, high, unit: str = "") -> Finding:
    """The high-trace robot's ``figure`` against the low-trace robot's: at most
    ``MARKEDLY_LESS`` of it."""
    claim = f"{claim} (here: at most {MARKEDLY_LESS:.0%} of the low robot's)"
    if low is None or high is None:
        return Finding(claim, "needs both evolved replays", None)
    return _ratio_finding(claim, high.figures[figure], low.figures[figure], unit)


def _ratio_finding(claim: str, hi: float, lo: float, unit: str = "") -> Finding:
    """``hi`` against ``lo``: holds when it is at most ``MARKEDLY_LESS`` of it."""
    ratio = hi / lo if lo else float("inf")
    return Finding(claim, f"{hi:.3f} vs {lo:.3f} (ratio {ratio:.2f}){unit}",
                   ratio <= MARKEDLY_LESS)


def _less_wave(low, high) -> Finding:
    return _markedly_less("High-activity human: the robot stays upright with markedly less "
                          "wave, mean |u - 0.5|", "wave_activity", low, high)


def held_out_games(found: Collection, experiment: str) -> Artefact | None:
    """The partners artefact of ``evolved-<experiment>-partners`` on ``<experiment>/held-out``
    (None if the folder has none)."""
    return next((a for a in found.partners
                 if robot_name(a) == f"evolved-{experiment}-partners"
                 and games_set(a) == f"{experiment}/held-out"), None)


def _less_wave_on_partners(found: Collection) -> Finding:
    """Experiment 1 on partners never met: the partner-pool robots' mean |u - 0.5| over their
    held-out games, the busy partners' robot against the passive partners'."""
    claim = (f"High-activity partners never met: the robot evolved beside busy partners "
             f"waves markedly less on its held-out partners than the one evolved beside "
             f"passive partners, mean |u - 0.5| (here: at most {MARKEDLY_LESS:.0%} of it)")
    low, high = held_out_games(found, "low"), held_out_games(found, "high")
    if low is None or high is None:
        return Finding(claim, "needs both partner robots played on their held-out sets", None)
    lo, hi = (float(np.mean(a["games/wave_activity"])) for a in (low, high))
    wins = "".join(f"; {name} won {a.summary['wins']} of {a.summary['traces']}"
                   for name, a in (("busy", high), ("passive", low)))
    return _ratio_finding(claim, hi, lo, wins)


def _fewer_wave_ticks(low, high, high_initiator: tuple[float, bool] | None) -> Finding:
    if high_initiator is not None and high_initiator[1]:
        note = f"; the robot evolved its 5-flop ball weight to {high_initiator[0]:.3f}"
    else:
        note = ("; the 5-flop's wiring is fixed (no --initiator-gene) and the ball touches "
                "the robot throughout")
    return _markedly_less("High-activity human: markedly fewer ticks in state 3, the wave",
                          "wave_share", low, high, note)


def _default_mode(idle: list, played: list) -> Finding:
    claim = ("With no ball, the default state 1 wins most 5-flop cycles and the robot stays "
             f"upright (its top never below {UPRIGHT:.0%} of its height)")
    if idle:
        shares = [state_shares(r, False)[0][DEFAULT] for r in idle]
        tops = [lowest_top(r, r.world.segment_length) / _height(r) for r in idle]
        text = (f"no-ball replays ({', '.join(r.trace for r in idle)}): state 1 share "
                f"{', '.join(f'{s:.2f}' for s in shares)}; lowest top "
                f"{', '.join(f'{t:.1%}' for t in tops)} of the height")
        return Finding(claim, text, min(shares) > 0.5 and min(tops) >= UPRIGHT)
    no_ball = sum(state_shares(r, False)[1] for r in played)
    if no_ball < MIN_TICKS:
        return Finding(claim, f"no no-ball replay, and only {no_ball} no-ball ticks in the "
                       "replays (anc replay ARTEFACT --no-ball makes one)", None)
    shares = [default_share_without_ball(r) for r in played]
    return Finding(claim, f"state 1 share of no-ball ticks: {', '.join(f'{s:.2f}' for s in shares)}"
                   f" ({no_ball} ticks)", min(shares) > 0.5)


def _height(replay) -> float:
    return replay.world.n_joints * replay.world.segment_length


def _ball_starts_wave(low, high, initiators: dict[str, tuple[float, bool]]) -> Finding:
    """Judged on the robots that kept the controller's ball weight, and on the low-trace one,
    which needs the wave; a busy-trace robot that evolved its initiator is shown, not judged
    (turning the call off is experiment 1's finding, not a fault of the wiring)."""
    claim = "With the ball touching, state 3 (the wave) wins most cycles"
    replays = [r for r in (low, high) if r is not None]
    if not replays:
        return Finding(claim, "no evolved replay", None)
    parts, judged = [], []
    for r in replays:
        weight, evolved = initiators.get(r.trace, (None, False))
        share = wave_share_touching(r)
        shown = f"{r.trace} {share:.2f}"
        if evolved:
            shown += f" (ball weight evolved to {weight:.3f}"
            shown += ")" if r is low else ", not judged)"
        parts.append(shown)
        if r is low or not evolved:
            judged.append(share)
    text = "state 3 share of ball-touching ticks: " + ", ".join(parts)
    return Finding(claim, text, min(judged) > 0.5 if judged else None)


def _dark_energy(low, high) -> Finding:
    lo_bound, hi_bound = INTRINSIC_RANGE
    claim = (f"'Dark energy': {lo_bound:.0%}-{hi_bound:.0%} of the controller's activity is "
             "intrinsic (n-flops, timing)")
    replays = [r for r in (low, high) if r is not None]
    if not replays:
        return Finding(claim, "no evolved replay", None)
    shares = [r.figures["intrinsic_share"] for r in replays]
    return Finding(claim, "intrinsic share " + ", ".join(f"{s:.0%}" for s in shares),
                   all(lo_bound <= s <= hi_bound for s in shares))
