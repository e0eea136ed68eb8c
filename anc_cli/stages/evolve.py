"""``anc evolve`` as a library call: load the inputs, start or resume, climb, checkpoint.

:func:`evolve_experiment` is everything the command does except parsing and printing. A run
writes its artefact at every checkpoint (atomically), so a crash or Ctrl-C loses at most the
last few seconds; ``resume`` continues from the artefact and ends exactly where an uninterrupted
run would. An evolved robot is played back by :mod:`anc_cli.stages.replay`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from anc_cli.atomic import WriteError, one_writer
from anc_cli.brain.genome import GeneLayout, initial_chromosome
from anc_cli.builds import mismatches
from anc_cli.config import ControllerConfig, differing
from anc_cli.evolve.climber import ClimbState, HillClimber, Strategy
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.driver import NO_TLS, Evaluator, TlsFiles, run
from anc_cli.evolve.fitness import Problem, evaluate
from anc_cli.evolve.race import most_score
from anc_cli.evolve.stop import StopRule
from anc_cli.seeding import run_stream
from anc_cli.sim.game import WON
from anc_cli.stages.verdict import below_bar, training_line
from anc_cli.store.evolution import EvolutionRecord, read_evolution, write_evolution
from anc_cli.store.format import ArtefactError, InputRef, input_ref
from anc_cli.store.trace import read_trace
from anc_cli.store.weights import load_brain

if TYPE_CHECKING:  # Dask is imported when a run asks for a cluster (it costs 0.5 s)
    from anc_cli.evolve.cluster import Client, ClusterEvaluator


@dataclass(frozen=True)
class EvolveRequest:
    """What ``anc evolve`` was asked: the traces are the partners, the first is partner 0."""

    traces: tuple[Path, ...]
    weights_dir: Path
    out: Path
    seed: int = 0
    workers: int = 1
    evolve: EvolveConfig = EvolveConfig()
    controller: ControllerConfig = ControllerConfig()
    stop: StopRule = StopRule()
    resume: bool = False
    checkpoint_every_s: float = 5.0
    scheduler: str | None = None  # a Dask scheduler's address or file: the games go there
    tls: TlsFiles = NO_TLS  # the client's certificates for a tls:// scheduler
    preset: str | None = None  # the named option set it was asked with (recorded, not compared)
    start: Path | None = None  # an evolution run whose best chromosome is the initial one


Progress = Callable[[ClimbState, float], None]


def load_problem(trace_paths: tuple[Path, ...], weights_dir: Path,
                 controller: ControllerConfig, seed: int) -> tuple[Problem, list[InputRef]]:
    """The problem of a run (traces, nets, wiring, seed) and the provenance of its inputs.

    ArtefactError for no trace, one given twice (the same contents under any name), two with
    one file name (the artefact names its inputs by it), or traces of different worlds."""
    if not trace_paths:
        raise ArtefactError(Path("--trace"), "no trace to evolve against")
    refs = [input_ref(path) for path in trace_paths]
    seen: dict[str, Path] = {}
    for path, ref in zip(trace_paths, refs, strict=True):
        if ref.sha256 in seen:
            raise ArtefactError(path, f"is given twice (the same trace as {seen[ref.sha256]})")
        if any(other.name == path.name for other in seen.values()):
            raise ArtefactError(path, "shares its file name with another trace of the set")
        seen[ref.sha256] = path
    traces = tuple(read_trace(path) for path in trace_paths)
    for path, trace in zip(trace_paths[1:], traces[1:], strict=True):
        if trace.world != traces[0].world:
            raise ArtefactError(path, f"was recorded in another world config than "
                                      f"{trace_paths[0]}")
    brain, weight_refs = load_brain(weights_dir, traces[0].world)
    problem = Problem(traces=traces, brain=brain, controller=controller, seed=seed)
    return problem, [*refs, *weight_refs]


def layout_of(problem: Problem) -> GeneLayout:
    return GeneLayout.for_robot(problem.trace.world.n_joints, problem.brain.wave.sizes[1],
                                problem.controller.initiator_gene, problem.controller.touch_gene)


def initial_of(problem: Problem) -> np.ndarray:
    """The run's initial chromosome (SPEC §6), from its seed's "initial" stream."""
    return initial_chromosome(layout_of(problem), problem.brain.wave.weights[0],
                              run_stream(problem.seed, "initial"), problem.controller.ball_weight,
                              problem.controller.touch_threshold)


def start_chromosome(request: EvolveRequest, problem: Problem,
                     layout: GeneLayout) -> tuple[np.ndarray, InputRef]:
    """The best chromosome of the run ``request.start`` (a warm start: its genes, shape
    ``(layout.size,)``) and its provenance. ArtefactError (one line) for a run evolved with
    another controller or in another world than the request's traces."""
    path = Path(request.start)
    record = read_evolution(path)
    if record.controller != request.controller:
        differ = _differences(record.controller, request.controller)
        raise ArtefactError(path, f"was evolved with {differ} (a start needs the same "
                                  f"controller options)")
    if record.world != problem.trace.world or record.layout != layout:
        raise ArtefactError(path, "was evolved in another world config than the traces'")
    return record.state.best().genes.copy(), input_ref(path)


def evolve_experiment(request: EvolveRequest, progress: Progress | None = None,
                      client: Client | None = None,
                      cluster_workers: int | None = None) -> dict[str, Any]:
    """Run (or resume) an evolution; returns the summary written into the artefact. With
    ``request.scheduler``, the games are played on that Dask cluster (through ``client`` when
    given: a sweep's runs share one, each guessing ahead for ``cluster_workers`` of its
    threads), else on ``request.workers`` local processes.

    :class:`anc_cli.lock.InUse` when another process is writing ``request.out``;
    :class:`anc_cli.atomic.WriteError` when a checkpoint cannot be written (a full disk), the
    last one kept, and the error says so."""
    with one_writer(request.out):
        return _evolve(request, progress, client, cluster_workers)


def _evolve(request: EvolveRequest, progress: Progress | None, client: Client | None,
            cluster_workers: int | None) -> dict[str, Any]:
    if request.scheduler is not None and client is None:  # bad TLS: one line, before any game
        from anc_cli.evolve.cluster import check_tls

        check_tls(request.scheduler, request.tls)
    problem, inputs = load_problem(request.traces, request.weights_dir, request.controller,
                                   request.seed)
    trace, layout = problem.trace, layout_of(problem)
    start = None if request.start is None else start_chromosome(request, problem, layout)
    if start is not None:
        inputs.append(start[1])
    stop = stop_rule(request, problem)
    record = _resumable(request, inputs) if request.resume and request.out.exists() else None
    if record is None:
        initial = initial_of(problem) if start is None else start[0]
        first = evaluate(problem, initial, 0)
        state, elapsed = ClimbState.start(initial, first, request.evolve), 0.0
    else:
        initial, state, elapsed = record.initial, record.state, record.elapsed_s
    began, evaluations_before = time.monotonic(), state.evaluations
    summary: dict[str, Any] = {}
    warnings = [] if record is None else _resumed_builds(record)
    kept = [] if record is None else [record.done]  # this run's checkpoints at request.out

    def checkpoint(state: ClimbState, elapsed_s: float, done: bool) -> None:
        summary.clear()
        rate = (state.evaluations - evaluations_before) / max(time.monotonic() - began, 1e-9)
        fired = stop.reasons(state, elapsed_s, request.evolve.replays_parent)
        summary.update(_summary(state, request, elapsed_s, fired, rate), warnings=warnings)
        try:
            write_evolution(request.out, state, initial, evolve=request.evolve,
                            controller=request.controller, world=trace.world, layout=layout,
                            seed=request.seed, inputs=inputs, elapsed_s=elapsed_s, done=done,
                            summary=summary, preset=request.preset)
        except WriteError as err:
            raise err.noted(_kept(request.out) if kept else "no checkpoint of it was written") \
                from None
        kept.append(done)

    with _evaluator(problem, request, client, cluster_workers, warnings) as evaluator:
        climber = _strategy(request, state, initial, layout, stop.most)
        run(climber, evaluator, stop,
            elapsed_s=elapsed, checkpoint=checkpoint,
            checkpoint_every_s=request.checkpoint_every_s, on_generation=progress)
    # how much look-ahead this leg threw away, how many games of raced-out mutants it did not
    # play, and how many mutants it followed along their parent's replay, not played (each
    # depends on the workers, never the result)
    return dict(summary, lookahead_discarded=evaluator.discarded,
                games_raced_out=evaluator.skipped, games_followed=evaluator.followed)


def stop_rule(request: EvolveRequest, problem: Problem) -> StopRule:
    """The request's stop rule, with ``until_unbeatable``'s bound worked out for ``problem``
    (ValueError where wins are not scored at the exit, or a win's time is priced: there is
    no bound)."""
    stop = request.stop
    if not stop.until_unbeatable:
        return stop
    most = most_score(problem, request.evolve)
    if most is None:
        raise ValueError("until_unbeatable needs win_height='exit' and no effort_clock: only "
                         "then has a score a most that a game reaches")
    return dataclasses.replace(stop, most=most)


def _strategy(request: EvolveRequest, state: ClimbState, initial: np.ndarray,
              layout: GeneLayout, most: float | None = None) -> Strategy:
    """The paper's hill climber (``most``: the stop rule's bound, with ``until_unbeatable``),
    or CMA-ES (rebuilt from the stored scores on a resume)."""
    cfg = request.evolve
    if cfg.strategy == "cma":
        from anc_cli.evolve.cmaes import CMAStrategy  # pycma: only for the runs that use it

        try:
            return CMAStrategy(cfg, state, request.seed, initial)
        except ValueError as err:
            raise ArtefactError(request.out, f"cannot be resumed: {err}") from None
    return HillClimber(cfg, state, request.seed, cfg.widths(layout), cfg.grows(layout),
                       initial, most)


@contextmanager
def _evaluator(problem: Problem, request: EvolveRequest, client: Client | None,
               cluster_workers: int | None,
               warnings: list[str]) -> Iterator[Evaluator | ClusterEvaluator]:
    """The run's evaluator: local processes, or the cluster (whose workers' builds unlike
    this process's are added to ``warnings``)."""
    if request.scheduler is None:
        with Evaluator(problem, request.workers) as evaluator:
            yield evaluator
        return
    from anc_cli.evolve.cluster import ClusterEvaluator, build_mismatches, connect

    with ExitStack() as stack:
        if client is None:
            client = stack.enter_context(connect(request.scheduler, tls=request.tls))
        warnings += [f"{worker}: its games may give other bits than this machine's"
                     for worker in build_mismatches(client)]
        yield stack.enter_context(ClusterEvaluator(problem, client, cluster_workers))


def _kept(out: Path) -> str:
    """What a failed checkpoint leaves: the last one, which ``--resume`` continues."""
    try:
        kept = read_evolution(out)
    except ArtefactError:
        return "no checkpoint of it was kept"
    return (f"its last checkpoint ({kept.state.evaluations} mutants) is kept: --resume "
            f"continues it once the file can be written")


def _resumed_builds(record: EvolutionRecord) -> list[str]:
    """A warning when the run was begun on other builds than this process's."""
    differ = mismatches(record.builds)
    if not differ:
        return []
    return [f"{record.path} was begun on other builds ({', '.join(differ)}): the resumed run "
            f"may not give the bits an uninterrupted one gives"]


def _summary(state: ClimbState, request: EvolveRequest, elapsed_s: float, reasons: list[str],
             rate: float) -> dict[str, Any]:
    best = state.best()
    return {
        "best_fitness": best.fitness,
        "best_score": best.score,
        "best_replays": best.samples,
        "selection": request.evolve.selection,
        "compare": request.evolve.compare,
        "best_index": best.index,
        "best_wave_activity": state.history_wave_activity[best.at],
        "won": state.history_outcome[best.at] == WON,
        "initial_fitness": state.history_fitness[0],
        "initial_won": state.history_outcome[0] == WON,
        "evaluations": state.evaluations,
        "accepted": state.accepted,
        "first_win_evaluation": _first_win(state),
        "seconds": round(elapsed_s, 2),
        "evaluations_per_second": round(rate, 3),
        "workers": request.workers if request.scheduler is None else None,
        "scheduler": request.scheduler,
        "children": request.evolve.children,
        "strategy": request.evolve.strategy,
        "preset": request.preset,
        "stopped": reasons,
        **_climb_summary(state, best.at),
        "trace": str(request.traces[0]),
        "traces": [str(path) for path in request.traces],
        **_partner_summary(state.history_games[best.at]),
    }


def _climb_summary(state: ClimbState, best_at: int) -> dict[str, Any]:
    """A run that restarted: how many climbs it began and which one the best is of."""
    if not state.history_climb:
        return {}
    return {"climbs": state.climb + 1, "best_climb": state.history_climb[best_at]}


def _partner_summary(games: list[tuple[str, float]]) -> dict[str, Any]:
    """The best's games against each partner (outcome, score): how many it won, each one's
    outcome, and whether that is below the bar (:mod:`anc_cli.stages.verdict`), in words."""
    wins = sum(o == WON for o, _ in games)
    return {"partners": len(games), "partner_wins": wins,
            "partner_outcomes": [o for o, _ in games],
            "below_bar": below_bar(wins, len(games)),
            "training": training_line(wins, len(games))}


def _first_win(state: ClimbState) -> int | None:
    for index, outcome in zip(state.history_evaluation, state.history_outcome, strict=True):
        if outcome == WON:
            return index
    return None


def _differences(recorded: Any, asked: Any) -> str:
    """The settings two configs of one dataclass set apart, by their field names (most are
    ``anc evolve`` options, ``--children`` for ``children``; a few only a world file or the
    library sets): ``children 1, not 4``, ``touch_gene off, not on``. A preset changed since
    a run began is named by what it changed."""
    def typed(value: Any) -> str:
        return ("on" if value else "off") if isinstance(value, bool) else str(value)

    return "; ".join(f"{name} {typed(getattr(recorded, name))}, not {typed(getattr(asked, name))}"
                     for name in differing(recorded, asked))


def _resumable(request: EvolveRequest, inputs: list[InputRef]) -> EvolutionRecord:
    """The run stored at ``request.out``, if it is the same experiment (else ArtefactError)."""
    record = read_evolution(request.out)
    if record.seed != request.seed:
        raise ArtefactError(record.path, f"was run with --seed {record.seed}, not {request.seed}")
    for recorded_config, asked in ((record.evolve, request.evolve),
                                   (record.controller, request.controller)):
        if recorded_config != asked:
            raise ArtefactError(record.path, f"was run with {_differences(recorded_config, asked)}"
                                             " (--resume continues the same run only)")
    recorded = {(ref.kind, Path(ref.path).name): ref.sha256 for ref in record.inputs}
    traces = [Path(ref.path).name for ref in record.inputs if ref.kind == "trace"]
    if traces != [Path(ref.path).name for ref in inputs if ref.kind == "trace"]:
        raise ArtefactError(record.path, f"was run against the traces {', '.join(traces)}")
    for ref in inputs:
        if recorded.get((ref.kind, Path(ref.path).name)) != ref.sha256:
            raise ArtefactError(record.path, f"was run on another {Path(ref.path).name} "
                                             f"({ref.path} has changed or differs)")
    return record
