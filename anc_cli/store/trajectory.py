"""The ``trajectory`` artefact: a replayed episode, every tick recorded (SPEC §8).

Per tick t (T ticks): ``time`` (T,) s; ``ball/position`` and ``ball/velocity`` (T, 2);
``robot/poses`` (T, n, 3) and ``wall/poses`` (T, m, 3) as x, y (m) and angle (rad);
``robot/sensors`` (T, 3n); ``robot/outputs`` (T, n) muscle commands u; ``robot/joint_angles``
(T, n) measured, rad; ``wall/state`` (T, 5): base x, foot x, groove compression (m), bulge
centre (joints), bulge size; ``human/move`` and ``human/bend`` (T,).

With the neural controller it also holds, under ``controller/``: ``presence`` (T,) p,
``position`` (T, n) q, ``flop5`` (T, 5) and ``flop3`` (T, 3) outputs, ``behaviour`` (T,) the
latched 5-flop state and ``command`` (T,) the 3-flop's (0-based, -1 before the first cycle),
``timing`` (T, n) the timing state, ``wave`` (T, n) the wave generator's outputs, and
``activity/<module>`` (T,) the sum of each module's outputs (SPEC §5 energy bookkeeping).
The rows are collected by :class:`anc_cli.stages.replay.TrajectoryRecorder`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from anc_cli.sim.game import EpisodeResult
from anc_cli.sim.trace import Trace
from anc_cli.store.format import InputRef, KindSpec, register_kind, write_artefact

PER_TICK = ("time", "ball/position", "ball/velocity", "robot/poses", "robot/outputs",
            "robot/sensors", "robot/joint_angles", "wall/poses", "wall/state", "human/move",
            "human/bend", "controller/behaviour", "controller/presence")  # a row a tick
TRAJECTORY = register_kind(
    KindSpec(kind="trajectory", schema=1, required=("ball/position", "ball/velocity"),
             same_length=(PER_TICK,))
)


def write_trajectory(path: os.PathLike | str, arrays: dict[str, np.ndarray],
                     result: EpisodeResult, trace: Trace, controller_name: str, seed: int,
                     inputs: list[InputRef], extra_config: dict | None = None,
                     extra_summary: dict | None = None) -> Path:
    """Write a ``trajectory`` artefact of a replay: its per-tick ``arrays``, and as summary
    the episode's, and ``extra_summary``."""
    config = {"world": trace.world.to_dict(), "controller": controller_name,
              **(extra_config or {})}
    return write_artefact(path, TRAJECTORY.kind, arrays, config=config, seed=seed,
                          inputs=inputs, meta={"controller": controller_name},
                          summary=dict(result.summary(), **(extra_summary or {})))
