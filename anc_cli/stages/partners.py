"""A robot against a set of partners: which traces it wins, and its win rate.

A set of traces is named by files and folders (:func:`trace_set`: a folder is its ``*.h5``
files in name order). :func:`play_set` plays an evolved robot or a baseline against each:
the evolved robot once with the noise of the evaluation that selected it (its run's own game,
exactly, when the trace is one of the run's partners) and on ``draws`` fresh noise draws, a
baseline once (it draws nothing). The result says, per trace, the outcome, the rise and the
bending, and over the set the wins and the win rate: training partners against held-out ones
is the generalisation figure of the partners issue.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anc_cli.evolve.fitness import Evaluation, evaluate_fresh, play_scored
from anc_cli.sim.baselines import make_baseline
from anc_cli.sim.game import WON
from anc_cli.stages.replay import evolved_robot
from anc_cli.store.format import ArtefactError, InputRef, input_ref
from anc_cli.store.trace import read_trace


def trace_set(paths: Sequence[Path]) -> tuple[Path, ...]:
    """The traces named by ``paths``: a file as given, a folder as its ``*.h5`` files in name
    order. ArtefactError for a path that does not exist or a folder with no traces."""
    traces: list[Path] = []
    for path in paths:
        if path.is_dir():
            found = sorted(path.glob("*.h5"))
            if not found:
                raise ArtefactError(path, "is a folder with no .h5 traces in it")
            traces.extend(found)
        elif not path.exists():
            raise ArtefactError(path, "no such file")
        else:
            traces.append(path)
    return tuple(traces)


@dataclass(frozen=True)
class PartnerGames:
    """One trace's games: the run's own noise (or a baseline's one game), then fresh draws."""

    trace: Path
    release_tick: int | None
    played: Evaluation
    fresh: tuple[Evaluation, ...] = ()

    def row(self) -> dict[str, Any]:
        row = {"trace": str(self.trace), "release_tick": self.release_tick,
               "outcome": self.played.outcome or "", "rise_m": self.played.rise,
               "wave_activity": self.played.wave_activity}
        if self.fresh:
            row["fresh_wins"] = sum(g.outcome == WON for g in self.fresh)
        return row


OnTrace = Callable[[int], None]


def play_set(traces: Sequence[Path], artefact: Path | None = None, baseline: str | None = None,
             weights_dir: Path | None = None, draws: int = 0,
             on_trace: OnTrace | None = None, accepted: int | None = None) -> dict[str, Any]:
    """Play an evolved robot (``artefact``: its best, or its ``accepted``-th accepted
    chromosome) or ``baseline`` against every trace; the summary has one row per trace
    (``games``) and the wins and win rates over the set. ``on_trace(k)`` is called after the
    k-th trace."""
    if (artefact is None) == (baseline is None):
        raise ValueError("give an evolution artefact or a baseline")
    if artefact is None and (draws or accepted is not None):
        raise ValueError("fresh draws and accepted chromosomes are for an evolved robot")
    played = []
    for k, path in enumerate(traces):
        played.append(_evolved_games(artefact, path, weights_dir, draws, accepted) if artefact
                      else _baseline_game(baseline, path))
        if on_trace is not None:
            on_trace(k + 1)
    summary = _summary(played, artefact, baseline, draws)
    if accepted is not None:
        summary["accepted"] = accepted
    return summary


def set_inputs(traces: Sequence[Path], artefact: Path | None = None) -> list[InputRef]:
    """The provenance of a set's games: the evolution artefact, if any, then every trace."""
    return [*([input_ref(artefact)] if artefact else []), *(input_ref(t) for t in traces)]


def _evolved_games(artefact: Path, path: Path, weights_dir: Path | None, draws: int,
                   accepted: int | None = None) -> PartnerGames:
    robot = evolved_robot(artefact, path, weights_dir, accepted)
    fresh = tuple(evaluate_fresh(robot.problem, robot.genes, d) for d in range(draws))
    return PartnerGames(path, robot.problem.trace.release_tick, robot.evaluation(), fresh)


def _baseline_game(name: str, path: Path) -> PartnerGames:
    trace = read_trace(path)
    return PartnerGames(path, trace.release_tick,
                        play_scored(trace, make_baseline(name, trace.world), 0))


def _summary(played: list[PartnerGames], artefact: Path | None, baseline: str | None,
             draws: int) -> dict[str, Any]:
    wins = sum(p.played.outcome == WON for p in played)
    summary: dict[str, Any] = {
        "controller": "anc" if artefact else baseline, "artefact": str(artefact or ""),
        "traces": len(played), "wins": wins, "win_rate": wins / len(played),
        "games": [p.row() for p in played]}
    if draws:
        fresh = sum(g.outcome == WON for p in played for g in p.fresh)
        summary.update(fresh_draws=draws, fresh_wins=fresh,
                       fresh_win_rate=fresh / (draws * len(played)))
    return summary
