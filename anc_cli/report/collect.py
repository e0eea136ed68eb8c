"""Find and sort the artefacts of a pipeline folder: nets, evolution runs and replays.

Experiments are keyed by their trace's file stem (``low``, ``high``): an evolution run by the
trace it was evolved on, a trajectory by its ``trace`` input. Runs against several traces and
robots played on sets of traces (``partners`` artefacts) are kept apart, for the
generalisation table. Everything the report shows is
computed here from the artefacts, so the figures, the tables and ``--json`` agree.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from anc_cli.brain.controller import DEFAULT, MODULES, WAVE, initiator_weight
from anc_cli.config import ControllerConfig, WorldConfig, from_dict
from anc_cli.stages.analysis import behaviour_figures
from anc_cli.store.evolution import EVOLUTION
from anc_cli.store.format import Artefact, ArtefactError, read_artefact
from anc_cli.store.partners import PARTNERS
from anc_cli.store.trajectory import TRAJECTORY
from anc_cli.store.weights import WEIGHTS

EXPERIMENTS = {"high": "Experiment 1: high-activity human",
               "low": "Experiment 2: low-activity human"}
TOUCH = 0.5  # presence p above which the ball counts as touching


@dataclass
class Trajectory:
    """One trajectory artefact and the figures of it."""

    artefact: Artefact
    trace: str  # trace stem
    controller: str  # anc, straight, wave
    with_ball: bool = True  # False: replayed with no ball in reach (``--no-ball``)

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        return self.artefact.datasets

    @property
    def release_tick(self) -> int:
        return int(self.artefact.summary.get("release_tick") or 0)

    @property
    def world(self) -> WorldConfig:
        return from_dict(WorldConfig, self.artefact.config.get("world", {}))

    @property
    def figures(self) -> dict:
        return dict(self.artefact.summary, **behaviour_figures(self.arrays, self.release_tick))


@dataclass
class Collection:
    """The artefacts of one folder, sorted by kind and experiment."""

    folder: Path
    nets: dict[str, Artefact] = field(default_factory=dict)
    evolutions: dict[str, Artefact] = field(default_factory=dict)  # trace stem -> run
    replays: dict[str, list[Trajectory]] = field(default_factory=dict)  # trace stem -> replays
    pool_runs: list[Artefact] = field(default_factory=list)  # runs against several traces
    partners: list[Artefact] = field(default_factory=list)  # robots played on sets of traces

    def evolved_replay(self, trace: str, with_ball: bool = True) -> Trajectory | None:
        """The evolved robot's replay on ``trace`` (with the ball, or with none in reach)."""
        return next((r for r in self.replays.get(trace, [])
                     if r.controller == "anc" and r.with_ball == with_ball), None)

    def evolved_replays(self) -> list[Trajectory]:
        """The evolved robots' replays with the ball, in the experiments' order."""
        return [r for t in self.experiments if (r := self.evolved_replay(t)) is not None]

    @property
    def experiments(self) -> list[str]:
        """Trace stems with a run or a replay, the paper's order first."""
        found = set(self.evolutions) | set(self.replays)
        return [t for t in EXPERIMENTS if t in found] + sorted(found - set(EXPERIMENTS))


def collect(folder: os.PathLike | str) -> Collection:
    """Read every ``*.h5`` directly in ``folder`` (ArtefactError on a bad one)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ArtefactError(folder, "is not a folder")
    found = Collection(folder)
    for path in sorted(folder.glob("*.h5")):
        _add(found, read_artefact(path))
    return found


def _add(found: Collection, artefact: Artefact) -> None:
    if artefact.kind == WEIGHTS.kind:
        found.nets[str(artefact.config.get("net"))] = artefact
    elif artefact.kind == EVOLUTION.kind and int(artefact.summary.get("partners", 1)) > 1:
        found.pool_runs.append(artefact)  # not an experiment of one trace: see partners
    elif artefact.kind == PARTNERS.kind:
        found.partners.append(artefact)
    elif artefact.kind == EVOLUTION.kind:
        found.evolutions[Path(str(artefact.summary.get("trace", artefact.path.stem))).stem] = \
            artefact
    elif artefact.kind == TRAJECTORY.kind:
        trace = next((Path(ref.path).stem for ref in artefact.inputs if ref.kind == "trace"), "?")
        replay = Trajectory(artefact, trace, str(artefact.config.get("controller", "?")),
                        bool(artefact.config.get("ball", True)))
        found.replays.setdefault(trace, []).append(replay)


def state_shares(replay: Trajectory, touching: bool) -> tuple[np.ndarray, int]:
    """Share of ticks in each 5-flop state (5,) among the ticks with the ball touching
    (p > 0.5) or not, after the first cycle, and how many ticks that is (zeros if none)."""
    behaviour = replay.arrays["controller/behaviour"]
    mask = (behaviour >= 0) & ((replay.arrays["controller/presence"] > TOUCH) == touching)
    count = int(mask.sum())
    shares = np.bincount(behaviour[mask], minlength=5)[:5] / count if count else np.zeros(5)
    return shares, count


def flop5_occupancy(with_ball: Trajectory, no_ball: Trajectory | None = None
                    ) -> dict[str, tuple[np.ndarray, int]]:
    """5-flop state shares and tick counts with the ball touching (from the replay with the
    ball) and with no ball (from the no-ball replay if there is one, else from the ticks of
    ``with_ball`` when the ball was not touching)."""
    return {"ball touching": state_shares(with_ball, True),
            "no ball": state_shares(no_ball if no_ball is not None else with_ball, False)}


def lowest_top(replay: Trajectory, segment_length: float) -> float:
    """The lowest the robot's top came over the replay, m (upright: n * segment length)."""
    poses = replay.arrays["robot/poses"]
    tops = poses[:, :, 1] + 0.5 * segment_length * np.abs(np.cos(poses[:, :, 2]))
    return float(tops.max(axis=1).min())


def activity_totals(replay: Trajectory) -> dict[str, float]:
    """Each module's summed activity over the whole replay."""
    return {m: float(np.sum(replay.arrays[f"controller/activity/{m}"])) for m in MODULES}


def run_ball_weight(run: Artefact) -> tuple[float, bool]:
    """The best robot's 5-flop ball weight (presence p -> state 3) and whether the run evolved
    it (the initiator gene, the chromosome's last) or kept the controller's fixed one."""
    controller = run.config.get("controller", {})
    if controller.get("initiator_gene", False):
        return initiator_weight(run["best"][-1]), True
    return float(controller.get("ball_weight", ControllerConfig.ball_weight)), False


def default_share_without_ball(replay: Trajectory) -> float:
    """Share of the no-ball ticks in state 1 (the default mode)."""
    return float(state_shares(replay, False)[0][DEFAULT])


def wave_share_touching(replay: Trajectory) -> float:
    """Share of the ball-touching ticks in state 3 (the wave)."""
    return float(state_shares(replay, True)[0][WAVE])
