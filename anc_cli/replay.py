"""Replaying a trace with a controller and recording every tick (SPEC §8).

The trajectory artefact holds, per tick t (T ticks): ``time`` (T,) s; ``ball/position`` and
``ball/velocity`` (T, 2); ``robot/poses`` (T, n, 3) and ``wall/poses`` (T, m, 3) as x, y (m) and
angle (rad); ``robot/sensors`` (T, 3n); ``robot/outputs`` (T, n) muscle commands u;
``robot/joint_angles`` (T, n) measured, rad; ``wall/state`` (T, 5): base x, foot x, groove
compression (m), bulge centre (joints), bulge size; ``human/move`` and ``human/bend`` (T,).

With the neural controller it also holds, under ``controller/``: ``presence`` (T,) p,
``position`` (T, n) q, ``flop5`` (T, 5) and ``flop3`` (T, 3) outputs, ``behaviour`` (T,) the
latched 5-flop state and ``command`` (T,) the 3-flop's (0-based, -1 before the first cycle),
``timing`` (T, n) the timing state, ``wave`` (T, n) the wave generator's outputs, and
``activity/<module>`` (T,) the sum of each module's outputs (SPEC §5 energy bookkeeping).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from anc_cli.artefacts import InputRef, write_artefact
from anc_cli.baselines import Controller
from anc_cli.config import WorldConfig
from anc_cli.episode import EpisodeResult, run_episode
from anc_cli.kinds import TRAJECTORY
from anc_cli.traces import Trace, TracePlayer
from anc_cli.world.human import HumanAction
from anc_cli.world.world import World


class TrajectoryRecorder:
    """Collects one row per tick of everything the trajectory artefact holds."""

    def __init__(self, controller: object | None = None) -> None:
        self.controller = controller  # read its ``last`` tick, if it has one
        self.rows: dict[str, list] = {name: [] for name in (
            "time", "ball/position", "ball/velocity", "robot/poses", "wall/poses",
            "robot/sensors", "robot/outputs", "robot/joint_angles", "wall/state",
            "human/move", "human/bend")}

    def __call__(self, world: World, outputs: np.ndarray, action: HumanAction) -> None:
        self._world_row(world, outputs, action)
        tick = getattr(self.controller, "last", None)
        if tick is not None:
            self._controller_row(tick)

    def _controller_row(self, tick) -> None:
        values = {"presence": tick.presence, "position": tick.position, "flop5": tick.flop5,
                  "flop3": tick.flop3, "behaviour": tick.behaviour, "command": tick.command,
                  "timing": tick.timing, "wave": tick.wave,
                  **{f"activity/{k}": v for k, v in tick.activity.items()}}
        for name, value in values.items():
            self.rows.setdefault(f"controller/{name}", []).append(value)

    def _world_row(self, world: World, outputs: np.ndarray, action: HumanAction) -> None:
        row = self.rows
        row["time"].append(world.time)
        row["ball/position"].append(world.ball_position())
        row["ball/velocity"].append(world.ball_velocity())
        row["robot/poses"].append(world.robot_poses())
        row["wall/poses"].append(world.wall_poses())
        row["robot/sensors"].append(world.sensors())
        row["robot/outputs"].append(np.array(outputs, dtype=float))
        row["robot/joint_angles"].append(world.joint_angles())
        row["wall/state"].append(list(world.wall_state().values()))
        row["human/move"].append(action.move)
        row["human/bend"].append(action.bend)

    def arrays(self) -> dict[str, np.ndarray]:
        arrays = {name: np.array(values) for name, values in self.rows.items()}
        arrays["human/move"] = arrays["human/move"].astype(np.int8)
        arrays["human/bend"] = arrays["human/bend"].astype(np.int8)
        for name in ("controller/behaviour", "controller/command"):
            if name in arrays:
                arrays[name] = arrays[name].astype(np.int8)
        return arrays


def replay(trace: Trace, controller: Controller, recorder: TrajectoryRecorder | None = None,
           with_ball: bool = True) -> EpisodeResult:
    """Play ``trace`` with ``controller`` in the trace's world from t = 0 until it ends.

    ``with_ball=False`` plays the human's keys with no ball in reach: it waits, never released,
    on the floor at the arena's far end (out of every sensor's range), so the robot runs on its
    own activity alone for the trace's whole length."""
    if with_ball:
        world, human = World(trace.world, trace.ball_start), TracePlayer(trace)
    else:
        world, human = World(trace.world, parked_ball(trace.world)), NoRelease(trace)
    return run_episode(world, human, controller, trace.ticks, on_tick=recorder)


def parked_ball(cfg: WorldConfig) -> tuple[float, float]:
    """A ball position far from the robot: on the floor by the arena's far wall."""
    return (cfg.arena_right - cfg.ball_radius - 0.02, cfg.ball_radius + 0.001)


class NoRelease(TracePlayer):
    """A trace's keys with the release left out."""

    def act(self, world: World) -> tuple[HumanAction, bool]:
        return super().act(world)[0], False


def write_trajectory(path: os.PathLike | str, recorder: TrajectoryRecorder,
                     result: EpisodeResult, trace: Trace, controller_name: str, seed: int,
                     inputs: list[InputRef], extra_config: dict | None = None,
                     extra_summary: dict | None = None) -> Path:
    """Write a ``trajectory`` artefact of a replay (its summary: the episode's, and
    ``extra_summary``)."""
    config = {"world": trace.world.to_dict(), "controller": controller_name,
              **(extra_config or {})}
    return write_artefact(path, TRAJECTORY.kind, recorder.arrays(), config=config, seed=seed,
                          inputs=inputs, meta={"controller": controller_name},
                          summary=dict(result.summary(), **(extra_summary or {})))
