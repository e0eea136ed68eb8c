"""``anc replay`` as library calls: an evolved robot or a baseline on a trace, every tick
recorded, and how it went (SPEC §8).

Every replay plays through the world's tick loop (:func:`anc_cli.sim.episode.play_trace`), the
one evolution's evaluations use, so an evolved chromosome replayed with its evaluation's noise
scores its stored fitness exactly. :class:`TrajectoryRecorder` keeps one row per tick of what
the trajectory artefact holds (:mod:`anc_cli.store.trajectory`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli.brain.controller import NETS, Brain, NeuralController
from anc_cli.config import ControllerConfig, WorldConfig
from anc_cli.evolve.climber import chromosome_at, noise_index, starts_climb
from anc_cli.evolve.fitness import (
    Evaluation,
    Problem,
    evaluate_fresh,
    make_controller,
    play_scored,
)
from anc_cli.seeding import run_stream
from anc_cli.sim.baselines import make_baseline
from anc_cli.sim.episode import play_trace
from anc_cli.sim.game import WON, EpisodeResult
from anc_cli.sim.trace import Trace
from anc_cli.sim.wall import HumanAction
from anc_cli.sim.world import World
from anc_cli.stages.analysis import behaviour_figures
from anc_cli.store.evolution import EvolutionRecord, read_evolution
from anc_cli.store.format import ArtefactError, InputRef, input_ref, sha256_file
from anc_cli.store.inputs import locate
from anc_cli.store.trace import read_trace
from anc_cli.store.trajectory import write_trajectory
from anc_cli.store.weights import load_brain, load_brain_files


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


@dataclass
class ReplayResult:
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

    def write(self, path: Path) -> Path:
        """The replay as a ``trajectory`` artefact at ``path``."""
        return write_trajectory(path, self.recorder.arrays(), self.result, self.trace,
                                self.name, seed=self.seed, inputs=self.inputs,
                                extra_config=self.config, extra_summary=self.extra_summary)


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


def replay_baseline(trace_path: Path, name: str, with_ball: bool = True) -> ReplayResult:
    """Replay ``trace_path`` with the baseline ``name`` (KeyError for an unknown one)."""
    trace = read_trace(trace_path)
    controller = make_baseline(name, trace.world)
    recorder = TrajectoryRecorder(controller)
    result = play_trace(trace, controller, recorder, with_ball)
    summary = dict(result.summary(), controller=name, trace=str(trace_path), ball=with_ball,
                   **behaviour_figures(recorder.arrays(), result.release_tick))
    return ReplayResult(summary, result, recorder, trace, name, 0, [input_ref(trace_path)],
                  {"ball": with_ball})


def replay_evolved(artefact: Path, trace_path: Path | None = None,
                   weights_dir: Path | None = None, accepted: int | None = None,
                   with_ball: bool = True, draws: int = 0,
                   on_draw: Callable[[int], None] | None = None) -> ReplayResult:
    """Replay the best (or the ``accepted``-th accepted) chromosome of an evolution run with
    the noise of the evaluation that measured it: its fitness is the stored one, exactly.

    ``draws`` > 0 also plays it (with the ball) on that many fresh noise draws; the summary
    gets ``fresh_draws``, ``fresh_wins`` and ``fresh_mean_rise_m``, and ``on_draw(k)`` is
    called after each."""
    chosen = evolved_robot(artefact, trace_path, weights_dir, accepted)
    controller = chosen.controller()
    recorder = TrajectoryRecorder(controller)
    result = play_trace(chosen.problem.trace, controller, recorder, with_ball)
    summary = dict(result.summary(), controller="anc", artefact=str(artefact), ball=with_ball,
                   trace=str(chosen.trace_path), evaluation=chosen.index,
                   stored_fitness=chosen.stored_fitness if with_ball else None,
                   **behaviour_figures(recorder.arrays(), result.release_tick))
    fresh = fresh_figures(chosen.problem, chosen.genes, draws, on_draw) if draws else {}
    summary.update(fresh)
    config = {"evaluation": chosen.index, "accepted": accepted, "ball": with_ball,
              "controller_config": chosen.problem.controller.to_dict()}
    return ReplayResult(summary, result, recorder, chosen.problem.trace, "anc", chosen.problem.seed,
                  chosen.inputs, config, fresh)


# ------------------------------------------------------------------ an evolved robot
@dataclass(frozen=True)
class EvolvedRobot:
    """One chromosome of a run, ready to play: it, its noise index, the problem and inputs."""

    problem: Problem
    genes: np.ndarray
    index: int  # the evaluation index
    noise: int  # the noise stream it ran with (its own index, or its generation's if paired)
    stored_fitness: float | None  # what evolve measured, when replaying on the run's own trace
    inputs: list[InputRef]
    trace_path: Path
    partner: int = 0  # the trace's partner number in the run (0 for one it never played)

    def controller(self) -> NeuralController:
        """Its controller for one game, with the noise of the evaluation that measured it (of
        its game with this partner, when the trace is one of the run's)."""
        return make_controller(self.problem, self.genes, self.noise, partner=self.partner)

    def evaluation(self) -> Evaluation:
        """Its game on the trace, scored as evolution scores one game."""
        return play_scored(self.problem.trace, self.controller(), self.index)


def evolved_robot(artefact: Path, trace_path: Path | None = None,
                  weights_dir: Path | None = None, accepted: int | None = None) -> EvolvedRobot:
    """The best chromosome of a run (or its ``accepted``-th accepted one; 0 is the initial),
    with the trace (default: the run's own, found by its hash: :func:`locate`) and the
    weights it was evolved with."""
    record = read_evolution(artefact)
    own_traces = [ref.sha256 for ref in record.inputs if ref.kind == "trace"]
    trace_path = trace_path or locate(record.input_of("trace"), Path(artefact))
    trace = read_trace(trace_path)
    if trace.world != record.world:
        raise ArtefactError(trace_path, f"was recorded in another world config than {artefact}")
    brain, weight_refs = _recorded_brain(record, weights_dir, trace.world)
    genes, index, fitness = _chosen(record, accepted)
    sha = input_ref(trace_path).sha256
    partner = own_traces.index(sha) if sha in own_traces else None
    problem = Problem(traces=(trace,), brain=brain, controller=record.controller,
                      seed=record.seed)
    # a run against one trace stores its game's fitness; against several, their mean
    alone = partner is not None and len(own_traces) == 1
    return EvolvedRobot(problem=problem, genes=genes, index=index,
                        noise=noise_index(index, record.evolve),
                        stored_fitness=fitness if alone else None,
                        inputs=[input_ref(artefact), input_ref(trace_path), *weight_refs],
                        trace_path=trace_path, partner=partner or 0)


def _recorded_brain(record: EvolutionRecord, weights_dir: Path | None,
                    world: WorldConfig) -> tuple[Brain, list[InputRef]]:
    """The nets ``record`` was evolved with: those in ``weights_dir`` (refused unless they
    are the recorded ones), else each found by its hash (:func:`locate`)."""
    if weights_dir is None:
        return load_brain_files({name: locate(record.input_of("weights", name), record.path)
                                 for name in NETS}, world)
    brain, refs = load_brain(weights_dir, world)
    recorded = {Path(ref.path).name: ref.sha256 for ref in record.inputs if ref.kind == "weights"}
    for ref in refs:
        if recorded.get(Path(ref.path).name) != ref.sha256:
            raise ArtefactError(ref.path, f"differs from the weights {record.path} was evolved "
                                          "with (sha256); pass --weights-dir with those")
    return brain, refs


@dataclass(frozen=True)
class LiveRobot:
    """An evolved robot to play beside live: the best chromosome of a run with the noise of
    the evaluation that measured it, its nets and its world (no training trace is read: a
    live game has its own partner), and the run's file with its sha256 at loading."""

    path: Path
    sha256: str
    brain: Brain
    genes: np.ndarray
    world: WorldConfig
    wiring: ControllerConfig
    seed: int
    noise: int

    def controller(self) -> NeuralController:
        """Its controller for one game: as :meth:`EvolvedRobot.controller` makes it on the
        run's first partner (``anc replay RUN``'s), to the bit."""
        return NeuralController(self.brain, self.genes, self.world, self.wiring,
                                run_stream(self.seed, "noise", self.noise, 0))

    def ref(self) -> InputRef:
        """It as an input of what is made beside it (a game)."""
        return InputRef(kind="evolution", path=str(self.path), sha256=self.sha256)


def live_robot(artefact: Path, weights_dir: Path | None = None) -> LiveRobot:
    """The best robot of the run ``artefact``, its nets found by their hash (ArtefactError,
    one line, for a file that is no finished run's or an input not found)."""
    sha = sha256_file(artefact)
    record = read_evolution(artefact)
    brain, _ = _recorded_brain(record, weights_dir, record.world)
    genes, index, _ = _chosen(record, None)
    return LiveRobot(path=Path(artefact), sha256=sha, brain=brain, genes=genes,
                     world=record.world, wiring=record.controller, seed=record.seed,
                     noise=noise_index(index, record.evolve))


def _chosen(record: EvolutionRecord, accepted: int | None) -> tuple[np.ndarray, int, float]:
    state = record.state
    if accepted is None:
        best = state.best()
        return best.genes, best.index, best.fitness
    if record.evolve.strategy != "hill":
        raise ArtefactError(record.path, f"is a {record.evolve.strategy} run, which keeps its "
                                         f"best only: --accepted is for the hill climber's")
    if not 0 <= accepted < len(state.history_evaluation):
        raise ArtefactError(record.path, f"has accepted chromosomes 0 .. "
                                         f"{len(state.history_evaluation) - 1}, not {accepted}")
    cfg, layout = record.evolve, record.layout
    genes = chromosome_at(record.initial, state.history_evaluation[1:accepted + 1], cfg,
                          record.seed, cfg.widths(layout), cfg.grows(layout),
                          state.history_score[:accepted + 1],
                          state.history_climb[:accepted + 1])
    # a climb's start is the initial chromosome, evaluation 0
    index = 0 if starts_climb(state.history_climb, accepted) else state.history_evaluation[accepted]
    return genes, index, state.history_fitness[accepted]
