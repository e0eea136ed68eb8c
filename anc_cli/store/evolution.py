"""The ``evolution`` artefact: a run's best chromosome, its history, and all it needs to resume.

Datasets: ``best`` (192,) the parent (the fittest chromosome so far); ``initial`` (192,) where
the run started; ``history/evaluation`` (A,) the evaluation index of each accepted chromosome
(0 is the initial one) and ``history/fitness`` (A,) its fitness, m; ``history/score`` (A,) what
selection compared (the rise, m, by default); ``history/outcome`` (A,) won, lost or empty;
``history/wave_activity`` (A,) how much it bent, mean |u - 0.5| (NaN in runs made before it was
kept); ``history/game_outcome`` and ``history/game_score`` (A, P) each of its games against the
run's P partners (the traces, in ``inputs`` order; made from the outcome and score in runs made
before them, which had one partner);
``genome/names`` (192,) each gene's name; in a run that restarts (``--restart-after``,
``--climb-length``), ``best`` is the best climb's parent, ``parent`` (192,) the climb under
way's, ``history/climb`` (A,) each entry's climb (the first entry of each is the initial
chromosome again, its evaluation index the count made before it) and ``champion`` (192,) the
best parent of the climbs ended, if any; with ``--strategy cma``, ``history/all_scores`` (E,)
every evaluation's score, in index order. ``config`` holds the climber, controller and world
configs and the gene layout (its blocks and their shapes: the one record of the chromosome's
shape, read back from here, never rebuilt from defaults); ``meta`` the counts, the best's
evaluation index (which names its noise stream), the time spent and whether the run is done;
``inputs`` the trace and the four weight artefacts with their sha256.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.brain.genome import INITIATOR, TOUCH, GeneLayout
from anc_cli.config import ControllerConfig, WorldConfig, from_dict
from anc_cli.evolve.climber import ClimbState
from anc_cli.evolve.config import EvolveConfig
from anc_cli.store.format import (
    ArtefactError,
    InputRef,
    KindSpec,
    read_artefact,
    register_kind,
    write_artefact,
)

EVOLUTION = register_kind(
    KindSpec(
        kind="evolution",
        schema=1,
        required=("best", "history/evaluation", "history/fitness"),
        finite=("best", "parent", "champion"),
        same_length=(("history/evaluation", "history/fitness", "history/score",
                      "history/outcome", "history/wave_activity", "history/game_outcome",
                      "history/game_score", "history/climb"),),
    )
)


@dataclass
class EvolutionRecord:
    """An evolution artefact read back."""

    path: Path
    state: ClimbState
    initial: np.ndarray
    evolve: EvolveConfig
    controller: ControllerConfig
    world: WorldConfig
    layout: GeneLayout
    seed: int
    inputs: list[InputRef]
    elapsed_s: float
    done: bool
    summary: dict[str, Any]
    builds: dict[str, str] = field(default_factory=dict)  # what wrote it (anc_cli.builds)

    def input_of(self, kind: str, name: str | None = None) -> InputRef:
        """The recorded input of ``kind`` (a weights input by its file name ``<name>.h5``)."""
        for ref in self.inputs:
            if ref.kind == kind and (name is None or Path(ref.path).stem == name):
                return ref
        raise ArtefactError(self.path, f"records no {name or kind} input")


def write_evolution(path: os.PathLike | str, state: ClimbState, initial: np.ndarray, *,
                    evolve: EvolveConfig, controller: ControllerConfig, world: WorldConfig,
                    layout: GeneLayout, seed: int, inputs: list[InputRef], elapsed_s: float,
                    done: bool, summary: dict[str, Any], preset: str | None = None) -> Path:
    """Write (atomically) the state of a run: a checkpoint, or with ``done`` its result
    (``preset``: the named option set the run was asked with, kept in its config)."""
    best = state.best()
    datasets = {
        "best": best.genes,
        "initial": initial,
        "history/evaluation": np.array(state.history_evaluation, dtype=np.int64),
        "history/fitness": np.array(state.history_fitness, dtype=float),
        "history/outcome": np.array(state.history_outcome, dtype=str),
        "history/score": np.array(state.history_score, dtype=float),
        "history/wave_activity": np.array(state.history_wave_activity, dtype=float),
        "history/game_outcome": np.array([[o for o, _ in games] for games in state.history_games],
                                         dtype=str),
        "history/game_score": np.array([[v for _, v in games] for games in state.history_games],
                                       dtype=float),
        "genome/names": np.array(layout.names(), dtype=str),
    }
    if state.history_climb:  # a run that restarted: what resumes the climb under way
        datasets["parent"] = state.parent
        datasets["history/climb"] = np.array(state.history_climb, dtype=np.int64)
        if state.champion is not None:
            datasets["champion"] = state.champion
    if state.scores:  # (cma) every evaluation's score: what a resume tells the strategy again
        datasets["history/all_scores"] = np.array(state.scores, dtype=float)
    config = {"evolve": evolve.to_dict(), "controller": controller.to_dict(),
              "world": world.to_dict(), "layout": layout.to_dict(),
              **({"preset": preset} if preset else {})}
    meta = {"evaluations": state.evaluations, "accepted": state.accepted,
            "best_fitness": best.fitness, "best_index": best.index,
            "best_score": best.score, "best_samples": best.samples,
            "elapsed_s": elapsed_s, "done": done}
    if state.history_climb:
        meta.update(parent_fitness=state.parent_fitness, parent_index=state.parent_index,
                    parent_score=state.parent_score, parent_samples=state.parent_samples,
                    champion_at=state.champion_at)
        if state.champion is not None:
            meta.update(champion_score=state.champion_score,
                        champion_samples=state.champion_samples)
    return write_artefact(path, EVOLUTION.kind, datasets, config=config, seed=seed,
                          inputs=inputs, meta=meta, summary=summary)


def _older_defaults(evolve: dict) -> dict:
    """The climber config of a run made before a setting existed, as that run behaved: W3
    mutated by ``mutation_size`` like every gene, and the touch gene by it too (so its
    accepted chromosomes rebuild exactly), a win scored the ball's centre, and bending cost
    nothing."""
    older = {"effort_cost": 0.0, "win_height": "ball"}
    if "mutation_size" in evolve:
        older["w3_mutation_size"] = evolve["mutation_size"]
        older["touch_mutation_size"] = evolve["mutation_size"]
    return {**older, **evolve}


def _history_wave(artefact) -> list[float]:
    """``history/wave_activity``, or NaN for each accepted chromosome of an older run."""
    if "history/wave_activity" in artefact:
        return [float(v) for v in artefact["history/wave_activity"]]
    return [math.nan] * len(artefact["history/evaluation"])


def _history_games(artefact, outcomes: list[str], scores: list[float]
                   ) -> list[list[tuple[str, float]]]:
    """``history/game_*``, or each accepted chromosome's one game in a run made before them."""
    if "history/game_outcome" not in artefact:
        return [[(o, v)] for o, v in zip(outcomes, scores, strict=True)]
    outcome, score = artefact["history/game_outcome"], artefact["history/game_score"]
    if outcome.ndim != 2 or outcome.shape != score.shape:
        raise ValueError(f"history/game_outcome {outcome.shape} and history/game_score "
                         f"{score.shape} are not one (accepted, partners) table")
    return [[(str(o), float(v)) for o, v in zip(row_o, row_v, strict=True)]
            for row_o, row_v in zip(outcome, score, strict=True)]


def _read_climbs(artefact, state: ClimbState) -> None:
    """A run that restarted: the climb under way's parent (``best`` may be an ended climb's)
    and its replays, each entry's climb and the best of the ended climbs, with its score."""
    meta = artefact.meta
    state.history_climb = [int(v) for v in artefact["history/climb"]]
    state.parent = np.asarray(artefact["parent"], dtype=float)
    state.parent_fitness = float(meta["parent_fitness"])
    state.parent_index, state.parent_score = int(meta["parent_index"]), float(meta["parent_score"])
    state.parent_samples = int(meta.get("parent_samples", 1))
    state.champion_at = int(meta["champion_at"])
    if "champion" in artefact:
        state.champion = np.asarray(artefact["champion"], dtype=float)
    if len(state.history_climb) != len(state.history_evaluation) or \
            (state.champion is None) != (state.champion_at < 0) or \
            state.champion_at >= len(state.history_evaluation):
        raise ValueError("history/climb, champion and the history do not agree")
    if state.champion is not None:  # (a run made before the mean: its entry's stored score)
        state.champion_score = float(meta.get("champion_score",
                                              state.history_score[state.champion_at]))
        state.champion_samples = int(meta.get("champion_samples", 1))


def read_evolution(path: os.PathLike | str) -> EvolutionRecord:
    """Read an evolution artefact; ArtefactError on any inconsistency."""
    artefact = read_artefact(path, EVOLUTION.kind)
    where = artefact.path
    try:
        evolve = from_dict(EvolveConfig, _older_defaults(artefact.config["evolve"]))
        controller = from_dict(ControllerConfig, artefact.config["controller"])
        world = from_dict(WorldConfig, artefact.config["world"])
        meta = artefact.meta
        state = ClimbState(
            parent=np.asarray(artefact["best"], dtype=float),
            parent_fitness=float(meta["best_fitness"]),
            parent_index=int(meta["best_index"]),
            parent_score=float(meta["best_score"]),
            parent_samples=int(meta.get("best_samples", 1)),
            evaluations=int(meta["evaluations"]),
            accepted=int(meta["accepted"]),
            history_evaluation=[int(v) for v in artefact["history/evaluation"]],
            history_fitness=[float(v) for v in artefact["history/fitness"]],
            history_outcome=[str(v) for v in artefact["history/outcome"]],
            history_score=[float(v) for v in artefact["history/score"]],
            history_wave_activity=_history_wave(artefact),
        )
        state.history_games = _history_games(artefact, state.history_outcome,
                                             state.history_score)
        if "history/all_scores" in artefact:
            state.scores = [float(v) for v in artefact["history/all_scores"]]
        if "history/climb" in artefact:
            _read_climbs(artefact, state)
        elapsed, done = float(meta["elapsed_s"]), bool(meta["done"])
        layout = GeneLayout.from_dict(artefact.config["layout"])
    except (KeyError, TypeError, ValueError) as err:
        raise ArtefactError(where, f"bad evolution metadata ({err})") from None
    _check_layout(where, layout, world, controller)
    if state.parent.shape != (layout.size,):
        raise ArtefactError(where, f"best chromosome has {state.parent.size} genes, "
                                   f"the layout needs {layout.size}")
    lengths = {len(v) for v in (state.history_evaluation, state.history_fitness,
                                 state.history_wave_activity, state.history_games)}
    if len(lengths) != 1:
        raise ArtefactError(where, "the history/ datasets differ in length")
    partners = sum(ref.kind == "trace" for ref in artefact.inputs)
    if any(len(games) != partners for games in state.history_games):
        raise ArtefactError(where, f"history/game_* has not one game for each of its "
                                   f"{partners} traces")
    return EvolutionRecord(path=where, state=state, initial=np.asarray(artefact["initial"]),
                           evolve=evolve, controller=controller, world=world, layout=layout,
                           seed=artefact.seed, inputs=artefact.inputs, elapsed_s=elapsed,
                           done=done, summary=artefact.summary, builds=artefact.builds)


def _check_layout(where: Path, layout: GeneLayout, world: WorldConfig,
                  controller: ControllerConfig) -> None:
    """The stored layout must fit the stored robot: one W3 row per joint, an initiator block
    exactly when the controller evolves it."""
    blocks = {block.name: block.shape for block in layout.blocks}
    if blocks["w3"] != (world.n_joints, 3) or blocks["wave_w0"][0] != world.n_joints:
        raise ArtefactError(where, f"gene layout {layout.to_dict()['blocks']} does not fit a "
                                   f"{world.n_joints}-joint robot")
    if layout.has(INITIATOR) != controller.initiator_gene:
        raise ArtefactError(where, "gene layout and controller config disagree on the "
                                   "initiator gene")
    if layout.has(TOUCH) != controller.touch_gene:
        raise ArtefactError(where, "gene layout and controller config disagree on the "
                                   "touch gene")
