"""The ``partners`` artefact: one robot played against a set of traces (``anc replay --trace
SET --out``), the generalisation figure of the partners issue.

Datasets, one row per trace (T traces, in the order played): ``games/trace`` (T,) the trace's
path, ``games/outcome`` (T,) won, lost or empty (held), ``games/rise`` (T,) m,
``games/wave_activity`` (T,) mean |u - 0.5| from the release on, ``games/release_tick`` (T,)
(-1 for none) and ``games/fresh_wins`` (T,) wins on the fresh noise draws (0 with none).
``summary`` holds the controller, the wins and the win rates; ``inputs`` the evolution
artefact (for an evolved robot) and every trace.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.store.format import (
    ArtefactError,
    InputRef,
    KindSpec,
    read_artefact,
    register_kind,
    write_artefact,
)

PARTNERS = register_kind(
    KindSpec(kind="partners", schema=1,
             required=("games/trace", "games/outcome", "games/rise", "games/wave_activity",
                       "games/release_tick", "games/fresh_wins"),
             finite=("games/rise",),
             same_length=(("games/trace", "games/outcome", "games/rise", "games/wave_activity",
                           "games/release_tick", "games/fresh_wins"),))
)


def write_partners(path: os.PathLike | str, summary: dict[str, Any],
                   inputs: list[InputRef]) -> Path:
    """Write (atomically) what :func:`anc_cli.stages.partners.play_set` returned."""
    games = summary["games"]
    datasets = {
        "games/trace": np.array([g["trace"] for g in games], dtype=str),
        "games/outcome": np.array([g["outcome"] for g in games], dtype=str),
        "games/rise": np.array([g["rise_m"] for g in games], dtype=float),
        "games/wave_activity": np.array([g["wave_activity"] for g in games], dtype=float),
        "games/release_tick": np.array([-1 if g["release_tick"] is None else g["release_tick"]
                                        for g in games], dtype=np.int64),
        "games/fresh_wins": np.array([g.get("fresh_wins", 0) for g in games], dtype=np.int64),
    }
    head = {k: v for k, v in summary.items() if k != "games"}
    return write_artefact(path, PARTNERS.kind, datasets, config={"controller":
                                                                  summary["controller"]},
                          seed=0, inputs=inputs, meta={"traces": len(games)}, summary=head)


def read_partners(path: os.PathLike | str) -> dict[str, Any]:
    """The summary and the per-trace rows of a ``partners`` artefact (ArtefactError when its
    tables differ in length)."""
    artefact = read_artefact(path, PARTNERS.kind)
    lengths = {len(artefact[name]) for name in PARTNERS.required}
    if len(lengths) != 1:
        raise ArtefactError(artefact.path, "the games/ datasets differ in length")
    return dict(artefact.summary, outcomes=[str(o) for o in artefact["games/outcome"]],
                traces_played=[str(t) for t in artefact["games/trace"]])
