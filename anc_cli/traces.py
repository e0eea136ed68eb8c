"""Human traces (SPEC §7): the keys pressed each tick, the ball's start and release tick.

A trace is replayed open loop: the stored keys are pressed again whatever the robot does, as in
the paper ("use stored move"). Its world config is the world it was recorded in; a trace is only
replayed in that world.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anc_cli.artefacts import ArtefactError, read_artefact, write_artefact
from anc_cli.config import WorldConfig, from_dict
from anc_cli.kinds import TRACE
from anc_cli.world.human import HumanAction
from anc_cli.world.world import World


@dataclass(frozen=True)
class Trace:
    """Keys per tick (``move`` and ``bend``, int8 arrays of equal length), release and origin."""

    move: np.ndarray
    bend: np.ndarray
    release_tick: int | None
    ball_start: tuple[float, float]
    producer: str  # "human" or "bot:low", "bot:high"
    world: WorldConfig

    @property
    def ticks(self) -> int:
        return len(self.move)

    @property
    def seconds(self) -> float:
        return self.ticks * self.world.control_dt

    def action(self, tick: int) -> HumanAction:
        return HumanAction(int(self.move[tick]), int(self.bend[tick]))


class TracePlayer:
    """Plays a stored trace back as the human: ``act(world)`` -> (action, release now?)."""

    def __init__(self, trace: Trace) -> None:
        self.trace = trace

    def act(self, world: World) -> tuple[HumanAction, bool]:
        tick = world.tick
        return self.trace.action(tick), tick == self.trace.release_tick


def write_trace(path: os.PathLike | str, trace: Trace, seed: int) -> Path:
    """Write ``trace`` as a ``trace`` artefact."""
    meta = {"release_tick": trace.release_tick, "ball_start": list(trace.ball_start),
            "producer": trace.producer}
    summary = {"producer": trace.producer, "seconds": round(trace.seconds, 3),
               "release_tick": trace.release_tick,
               "move_ticks": int(np.count_nonzero(trace.move)),
               "bend_ticks": int(np.count_nonzero(trace.bend))}
    datasets = {"actions/move": trace.move.astype(np.int8),
                "actions/bend": trace.bend.astype(np.int8)}
    return write_artefact(path, TRACE.kind, datasets, config=trace.world.to_dict(), seed=seed,
                          meta=meta, summary=summary)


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
