"""The ``trace`` artefact: a human's (or a bot's) keys per tick (:class:`anc_cli.sim.trace.Trace`).

Datasets ``actions/move`` and ``actions/bend`` (T,) int8 in {-1, 0, +1}; ``config`` is the world
it was recorded in; ``meta`` the release tick, the ball's start and the producer.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.config import WorldConfig, from_dict
from anc_cli.sim.trace import Trace
from anc_cli.store.format import (
    ArtefactError,
    InputRef,
    KindSpec,
    read_artefact,
    register_kind,
    write_artefact,
)

SUMMARISED = ("partner", "outcome", "player", "finished", "instruction")  # of a game played

TRACE = register_kind(
    KindSpec(kind="trace", schema=1, required=("actions/move", "actions/bend"),
             same_length=(("actions/move", "actions/bend"),))
)


def write_trace(path: os.PathLike | str, trace: Trace, seed: int,
                played: Mapping[str, Any] | None = None,
                inputs: list[InputRef] | None = None) -> Path:
    """Write ``trace`` as a ``trace`` artefact. ``played``: how a game played live went (the
    partner, the outcome shown, who played, ...), kept in ``meta["played"]``, and its partner,
    outcome and player in the summary (``anc info GAME.h5 --json``); ``inputs``: what it was
    made beside (a game: its partner robot's run, by path and sha256)."""
    meta = {"release_tick": trace.release_tick, "ball_start": list(trace.ball_start),
            "producer": trace.producer}
    summary = {"producer": trace.producer, "seconds": round(trace.seconds, 3),
               "release_tick": trace.release_tick,
               "move_ticks": int(np.count_nonzero(trace.move)),
               "bend_ticks": int(np.count_nonzero(trace.bend))}
    if played is not None:
        meta["played"] = dict(played)
        summary.update({name: played.get(name) for name in SUMMARISED})
    datasets = {"actions/move": trace.move.astype(np.int8),
                "actions/bend": trace.bend.astype(np.int8)}
    return write_artefact(path, TRACE.kind, datasets, config=trace.world.to_dict(), seed=seed,
                          meta=meta, summary=summary, inputs=inputs or [])


def read_trace(path: os.PathLike | str) -> Trace:
    """Read and validate a trace artefact (ArtefactError on any problem)."""
    artefact = read_artefact(path, TRACE.kind)
    move, bend = artefact["actions/move"], artefact["actions/bend"]
    if move.shape != bend.shape or move.ndim != 1:
        raise ArtefactError(path, "actions/move and actions/bend differ in shape")
    if not (np.isin(move, (-1, 0, 1)).all() and np.isin(bend, (-1, 0, 1)).all()):
        raise ArtefactError(path, "actions hold values other than -1, 0, 1")
    try:
        world = from_dict(WorldConfig, artefact.config)
        release = artefact.meta["release_tick"]
        start = tuple(float(v) for v in artefact.meta["ball_start"])
        producer = str(artefact.meta["producer"])
    except (KeyError, TypeError, ValueError) as err:
        raise ArtefactError(path, f"bad trace metadata ({err})") from None
    if release is not None and not 0 <= int(release) < len(move):
        raise ArtefactError(path, f"release tick {release} outside the trace's {len(move)} ticks")
    return Trace(move=move, bend=bend, release_tick=None if release is None else int(release),
                 ball_start=start, producer=producer, world=world)  # type: ignore[arg-type]
