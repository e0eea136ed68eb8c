"""``anc replay`` as library calls: replay a baseline or an evolved chromosome on a trace, with
everything recorded, and say how it went."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.analysis import behaviour_figures
from anc_cli.artefacts import InputRef, input_ref
from anc_cli.baselines import make_baseline
from anc_cli.episode import EpisodeResult
from anc_cli.evolve import Problem, evaluate_fresh, make_controller
from anc_cli.experiment import evolved_replay
from anc_cli.replay import TrajectoryRecorder, replay
from anc_cli.traces import Trace, read_trace
from anc_cli.world.game import WON


@dataclass
class Played:
    """One replay, ready to report and write as a trajectory."""

    summary: dict[str, Any]
    result: EpisodeResult
    recorder: TrajectoryRecorder
    trace: Trace
    name: str
    seed: int
    inputs: list[InputRef]
    config: dict[str, Any] | None = None
    extra_summary: dict[str, Any] | None = None  # what the artefact stores beyond the episode


def fresh_figures(problem: Problem, genes: np.ndarray, draws: int,
                  on_draw: Callable[[int], None] | None = None) -> dict[str, Any]:
    """How a chromosome does on ``draws`` fresh noise draws: wins, mean rise (m) and mean wave
    activity (each draw's mean |u - 0.5| from the release on)."""
    results = []
    for draw in range(draws):
        results.append(evaluate_fresh(problem, genes, draw))
        if on_draw is not None:
            on_draw(draw + 1)
    return {"fresh_draws": draws, "fresh_wins": sum(r.outcome == WON for r in results),
            "fresh_mean_rise_m": float(np.mean([r.rise for r in results])),
            "fresh_mean_wave_activity": float(np.mean([r.wave_activity for r in results]))}


def replay_baseline(trace_path: Path, name: str, with_ball: bool = True) -> Played:
    """Replay ``trace_path`` with the baseline ``name`` (KeyError for an unknown one)."""
    trace = read_trace(trace_path)
    controller = make_baseline(name, trace.world)
    recorder = TrajectoryRecorder(controller)
    result = replay(trace, controller, recorder, with_ball)
    summary = dict(result.summary(), controller=name, trace=str(trace_path), ball=with_ball,
                   **behaviour_figures(recorder.arrays(), result.release_tick))
    return Played(summary, result, recorder, trace, name, 0, [input_ref(trace_path)],
                  {"ball": with_ball})


def replay_evolved(artefact: Path, trace_path: Path | None = None,
                   weights_dir: Path | None = None, accepted: int | None = None,
                   with_ball: bool = True, draws: int = 0,
                   on_draw: Callable[[int], None] | None = None) -> Played:
    """Replay the best (or the ``accepted``-th accepted) chromosome of an evolution run with
    the noise of the evaluation that measured it: its fitness is the stored one, exactly.

    ``draws`` > 0 also plays it (with the ball) on that many fresh noise draws; the summary
    gets ``fresh_draws``, ``fresh_wins`` and ``fresh_mean_rise_m``, and ``on_draw(k)`` is
    called after each."""
    chosen = evolved_replay(artefact, trace_path, weights_dir, accepted)
    controller = make_controller(chosen.problem, chosen.genes, chosen.noise)
    recorder = TrajectoryRecorder(controller)
    result = replay(chosen.problem.trace, controller, recorder, with_ball)
    summary = dict(result.summary(), controller="anc", artefact=str(artefact), ball=with_ball,
                   trace=str(chosen.trace_path), evaluation=chosen.index,
                   stored_fitness=chosen.stored_fitness if with_ball else None,
                   **behaviour_figures(recorder.arrays(), result.release_tick))
    fresh = fresh_figures(chosen.problem, chosen.genes, draws, on_draw) if draws else {}
    summary.update(fresh)
    config = {"evaluation": chosen.index, "accepted": accepted, "ball": with_ball,
              "controller_config": chosen.problem.controller.to_dict()}
    return Played(summary, result, recorder, chosen.problem.trace, "anc", chosen.problem.seed,
                  chosen.inputs, config, fresh)
