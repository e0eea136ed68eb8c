"""One live learning job: an ``anc evolve`` run from a lineage's last robot on a person's games.

A job is exactly the run ``anc evolve --preset live --start PARENT --trace GAME ... --seed S
--weights-dir W --evaluations E --out OUT`` makes, E being the mutants it had evaluated (a job
also stops on a clock, about a game's length; the run stopped at E mutants is the same run
to the bit: :func:`learn_request` builds the request).
The job writes its artefact at every checkpoint, so a server
can take the best robot found so far while the job runs on (anytime), and a job run again
(its worker died) resumes from its last checkpoint to the same bits.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anc_cli.evolve.presets import PRESETS
from anc_cli.stages.evolve import EvolveRequest, evolve_experiment
from anc_cli.store.evolution import read_evolution
from anc_cli.store.inputs import locate

LIVE_PRESET = "live"
CHECKPOINT_S = 0.25  # how often a job writes its best so far, s (the next game may start on it)


@dataclass(frozen=True)
class LearnJob:
    """A participant's ``generation``-th job: ``games`` (trace paths, the first is partner 0)
    learnt from, starting at ``parent`` (an evolution artefact), with the nets in
    ``weights_dir``; its artefact goes to ``out``."""

    games: tuple[Path, ...]
    parent: Path
    weights_dir: Path
    out: Path
    seed: int
    generation: int
    evaluations: int | None = None  # the preset's budget, unless given
    seconds: float | None = None  # a wall-clock budget too (a person's game's length): the
    # job ends about when their next game does, and the one after it learns from that game


def learn_request(job: LearnJob) -> EvolveRequest:
    """The ``anc evolve`` request a job is: ``--preset live`` from the parent (whose
    controller options it keeps: a start needs them), resumed where its artefact stands."""
    evolve, _, stop = PRESETS[LIVE_PRESET].configs()
    parent = read_evolution(job.parent)
    if job.evaluations is not None:
        stop = dataclasses.replace(stop, evaluations=job.evaluations)
    if job.seconds is not None:
        stop = dataclasses.replace(stop, minutes=job.seconds / 60.0)
    return EvolveRequest(traces=job.games, weights_dir=job.weights_dir, out=job.out,
                         seed=job.seed, workers=1, evolve=evolve, controller=parent.controller,
                         stop=stop, resume=True, checkpoint_every_s=CHECKPOINT_S,
                         preset=LIVE_PRESET, start=job.parent)


def run_job(job: LearnJob) -> dict[str, Any]:
    """Run (or resume) ``job`` where it is called (a Dask worker); its summary."""
    summary = evolve_experiment(learn_request(job))
    return dict(summary, out=str(job.out), generation=job.generation)


def nets_folder(parent: Path) -> Path:
    """The folder holding ``parent``'s nets (found by their sha256 wherever they are)."""
    record = read_evolution(parent)
    weights = [ref for ref in record.inputs if ref.kind == "weights"]
    folders = {locate(ref, parent).parent for ref in weights}
    if len(folders) != 1:
        raise ValueError(f"{parent}: its nets are not in one folder")
    return folders.pop()
