"""``anc sweep`` as a library call: many independent evolutions, each resumable, and what the
report's statistics need of each.

A sweep is the cross of ``seeds`` and a grid of settings (``effort-cost=0,0.02``: any field
of :class:`~anc_cli.evolve.config.EvolveConfig` or :class:`~anc_cli.config.ControllerConfig`,
named as its ``anc evolve`` option). Each (setting, seed) is a *run* with files of its own
under the sweep's folder (``DIR/<setting>/seed-<k>``; without a grid ``DIR/seed-<k>``):

- ``seed-<k>.h5``: the evolution artefact, exactly what ``anc evolve --seed k`` writes;
- ``seed-<k>.replay.h5``: its best replayed (every tick, with ``draws`` fresh noise draws);
- ``seed-<k>.held-out.h5``: its best against a held-out set of partners, when one is given,
  on the run's noise and on ``held_out_draws`` fresh draws (the partners issue's bar asks for
  both).

What is replayed, and on how many draws, is a :class:`Replays`.

Running a sweep again continues the runs left unfinished and skips finished ones. The runs go
to ``workers`` local processes, one run a process (each plays its own games), or to a Dask
cluster, their drivers in threads here and their games on the cluster (tasks carry genes and
indices only). A run's files do not depend on which, nor on how many runs go at once.
"""

from __future__ import annotations

import dataclasses
import itertools
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor, wait
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anc_cli.config import ControllerConfig
from anc_cli.evolve.climber import ClimbState
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.driver import NO_TLS, TlsFiles
from anc_cli.evolve.worker import die_with
from anc_cli.stages.evolve import EvolveRequest, evolve_experiment
from anc_cli.stages.partners import play_set, set_inputs
from anc_cli.stages.replay import replay_evolved
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import read_artefact, read_header
from anc_cli.store.partners import write_partners

Setting = tuple[tuple[str, Any], ...]  # (option name, value) pairs, in the grid's order
PROGRESS_EVERY_S = 0.5  # between a run's progress reports


class SweepStopped(Exception):
    """The sweep was asked to stop (Ctrl-C): a run ends at its last checkpoint."""


# ------------------------------------------------------------------ what to run
def parse_seeds(text: str) -> tuple[int, ...]:
    """``0-9``, ``0,3,7`` or ``0-4,10``: the seeds, in order, each once (ValueError else)."""
    seeds: list[int] = []
    for part in text.split(","):
        low, dash, high = part.strip().partition("-")
        if not low.isdigit() or (dash and not high.isdigit()):
            raise ValueError(f"seeds {text!r}: give seeds as 0-9, 0,3,7 or 0-4,10")
        first, last = int(low), int(high) if dash else int(low)
        if last < first:
            raise ValueError(f"seeds {text!r}: {part} runs backwards")
        seeds += [s for s in range(first, last + 1) if s not in seeds]
    return tuple(seeds)


def parse_grid(items: list[str]) -> list[Setting]:
    """``["effort-cost=0,0.02", "children=1,2"]``: every setting of the grid's cross, each
    value of its field's type (ValueError for an unknown name or a value of the wrong type);
    no items: one setting, the empty one."""
    axes = []
    for item in items:
        name, equals, values = item.partition("=")
        name = name.strip()
        if not equals or not values.strip():
            raise ValueError(f"grid {item!r}: give NAME=V1,V2 (an anc evolve option's name)")
        kind = _field_type(name)
        axes.append([(name, _typed(name, kind, v.strip())) for v in values.split(",")])
    return [tuple(setting) for setting in itertools.product(*axes)]


def _field_type(name: str) -> type:
    field = name.replace("-", "_")
    for config in (EvolveConfig, ControllerConfig):
        defaults = {f.name: f.default for f in dataclasses.fields(config)}
        if field in defaults and isinstance(defaults[field], bool | int | float | str):
            return type(defaults[field])
    raise ValueError(f"grid: no evolve setting is called {name!r}")


def _typed(name: str, kind: type, text: str) -> Any:
    try:
        if kind is bool:
            return {"true": True, "1": True, "false": False, "0": False}[text.lower()]
        return kind(text)
    except (KeyError, ValueError):
        raise ValueError(f"grid: {name}={text} is not {KIND_NAMES[kind]}") from None


KIND_NAMES = {bool: "true or false", int: "a whole number", float: "a number", str: "a word"}


def run_path(folder: Path, seed: int) -> Path:
    """Where the run of ``seed`` keeps its evolution artefact in a setting's ``folder``."""
    return folder / f"seed-{seed}.h5"


def is_run_path(path: Path) -> bool:
    """Whether ``path`` is a run's evolution artefact (not its replay or held-out games)."""
    seed = path.stem.removeprefix("seed-")
    return path.suffix == ".h5" and seed != path.stem and seed.isdigit()


def replay_path(out: Path) -> Path:
    """A run's replay of its best, beside its evolution artefact ``out``."""
    return out.with_suffix(".replay.h5")


def held_out_path(out: Path) -> Path:
    """A run's games against the held-out partners, beside its evolution artefact."""
    return out.with_suffix(".held-out.h5")


def label(setting: Setting) -> str:
    """A setting's folder name: ``effort-cost=0.02,children=2`` (empty for no grid)."""
    return ",".join(f"{name}={value}" for name, value in setting)


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its setting, its seed and its request (``request.out`` its
    evolution artefact; the replay and the held-out games beside it)."""

    setting: Setting
    seed: int
    request: EvolveRequest

    @property
    def out(self) -> Path:
        return self.request.out

    @property
    def replay(self) -> Path:
        return replay_path(self.out)

    @property
    def held_out(self) -> Path:
        return held_out_path(self.out)


def plan(base: EvolveRequest, seeds: tuple[int, ...], grid: list[Setting],
         out_dir: Path) -> list[SweepRun]:
    """Every run of the sweep, setting by setting, seed by seed (ValueError for a setting
    the configs refuse)."""
    runs = []
    for setting in grid:
        evolve, controller = _configured(base, setting)
        folder = out_dir / label(setting) if setting else out_dir
        for seed in seeds:
            request = dataclasses.replace(base, seed=seed, evolve=evolve, controller=controller,
                                          out=run_path(folder, seed), resume=True)
            runs.append(SweepRun(setting, seed, request))
    return runs


def _configured(base: EvolveRequest, setting: Setting) -> tuple[EvolveConfig, ControllerConfig]:
    fields = {name.replace("-", "_"): value for name, value in setting}
    evolve_names = {f.name for f in dataclasses.fields(EvolveConfig)}
    evolve = {k: v for k, v in fields.items() if k in evolve_names}
    controller = {k: v for k, v in fields.items() if k not in evolve_names}
    return (dataclasses.replace(base.evolve, **evolve),
            dataclasses.replace(base.controller, **controller))


@dataclass(frozen=True)
class Replays:
    """What each run's best is played on once it has evolved: its trace, on ``draws`` fresh
    noise draws besides the run's own (``seed-K.replay.h5``), and the ``held_out`` traces, on
    the run's noise and ``held_out_draws`` fresh draws (``seed-K.held-out.h5``; none without
    a held-out set)."""

    draws: int = 4
    held_out: tuple[Path, ...] = ()
    held_out_draws: int = 2

    def wanted(self, run: SweepRun) -> dict[Path, int]:
        """The run's replay files, each with the fresh draws it is to have."""
        return {run.replay: self.draws,
                **({run.held_out: self.held_out_draws} if self.held_out else {})}


def status(run: SweepRun, replays: Replays) -> str:
    """``new``, ``unfinished`` (its evolution or replays are to be done: a replay on fewer
    fresh draws than ``replays`` asks is played again) or ``finished``. ArtefactError for a
    run's file that cannot be read."""
    if not run.out.exists():
        return "new"
    if not read_evolution(run.out).done:
        return "unfinished"
    # every file read whole (a list, not a short-circuit): a damaged one is said now, not
    # replaced unseen
    made = [path.exists() and read_artefact(path).summary.get("fresh_draws", 0) >= draws
            for path, draws in replays.wanted(run).items()]
    return "finished" if all(made) else "unfinished"


# ------------------------------------------------------------------ one run
Report = Callable[[str, dict[str, Any]], None]  # report(run's out, what it did)


def finish_run(run: SweepRun, replays: Replays, report: Report,
               stop: threading.Event | Any, client: Any = None,
               cluster_workers: int | None = None) -> dict[str, Any]:
    """Evolve (or resume) one run to its end, then replay its best: returns its figures."""
    last = [0.0]

    def progress(state: ClimbState, elapsed_s: float) -> None:
        if stop.is_set():
            raise SweepStopped
        if time.monotonic() - last[0] >= PROGRESS_EVERY_S:
            last[0] = time.monotonic()
            report(str(run.out), {"evaluations": state.evaluations,
                                  "best_fitness": state.best().fitness})

    summary = evolve_experiment(run.request, progress, client, cluster_workers)
    replay_evolved(run.out, draws=replays.draws).write(run.replay)
    if replays.held_out:
        games = play_set(replays.held_out, run.out, draws=replays.held_out_draws)
        write_partners(run.held_out, games, set_inputs(replays.held_out, run.out))
    figures = figures_of(run, summary)
    report(str(run.out), dict(figures, done=True))
    return figures


def figures_of(run: SweepRun, summary: dict[str, Any] | None = None) -> dict[str, Any]:
    """A run's headline figures, from its evolution's ``summary`` (read from its artefact if
    not given) and its replays' files (their headers: :func:`status` has read them whole)."""
    summary = read_header(run.out)["summary"] if summary is None else summary
    figures = {"out": str(run.out), "seed": run.seed, "setting": label(run.setting),
               "best_fitness": summary["best_fitness"], "won": summary["won"],
               "evaluations": summary["evaluations"],
               "first_win_evaluation": summary["first_win_evaluation"],
               "fresh_wins": read_header(run.replay)["summary"].get("fresh_wins"),
               "warnings": summary.get("warnings", [])}
    if run.held_out.exists():
        held = read_header(run.held_out)["summary"]
        figures["held_out_win_rate"] = held["win_rate"]
        if held.get("fresh_draws"):
            figures["held_out_fresh_win_rate"] = held["fresh_win_rate"]
    return figures


# ------------------------------------------------------------------ the sweep
def run_sweep(runs: list[SweepRun], replays: Replays, workers: int,
              scheduler: str | None, report: Report,
              tls: TlsFiles = NO_TLS) -> dict[str, Any]:
    """Run every unfinished run of ``runs`` (``workers`` at once locally, or on the cluster
    at ``scheduler``), each replayed as ``replays`` says; returns the sweep's summary.
    ``report(out, figures)`` is called here, in this thread, as runs go on and end.
    KeyboardInterrupt once the runs under way have stopped at their last checkpoints.
    ``tls``: the certificates for a ``tls://`` scheduler."""
    runs = [_placed(run, scheduler) for run in runs]
    statuses = {run.out: status(run, replays) for run in runs}
    todo = [run for run in runs if statuses[run.out] != "finished"]
    results: dict[Path, dict[str, Any]] = {}
    for run in runs:
        if statuses[run.out] == "finished":
            results[run.out] = figures_of(run)
            report(str(run.out), dict(results[run.out], done=True))
    if todo:
        with _runner(len(todo), workers, scheduler, tls) as runner:
            futures = {runner.submit(run, replays): run for run in todo}
            try:
                for future in runner.as_done(futures, report):
                    results[futures[future].out] = future.result()
            except BaseException:
                runner.stop.set()  # each run stops at its next generation, checkpoint kept
                wait(futures)
                raise
    return {"runs": len(runs), "finished_now": len(todo), "skipped": len(runs) - len(todo),
            "results": [dict(results[run.out], status=statuses[run.out]) for run in runs],
            "workers": None if scheduler else workers, "scheduler": scheduler}


def _placed(run: SweepRun, scheduler: str | None) -> SweepRun:
    """The run as the sweep plays it: locally one process a run (``workers=1``: its games in
    that process), or its games on the cluster."""
    return dataclasses.replace(run, request=dataclasses.replace(run.request, workers=1,
                                                                scheduler=scheduler))


class _Runner:
    """Where the runs go: :meth:`submit` one, :meth:`as_done` their futures as they end,
    passing on their reports; ``stop`` asks every run to stop."""

    def __init__(self, pool: Executor, stop, queue=None, client=None,
                 cluster_workers: int | None = None) -> None:
        self.pool, self.stop, self.queue = pool, stop, queue
        self.client, self.cluster_workers = client, cluster_workers
        self._reports: list[tuple[str, dict]] = []  # from the runs' threads (cluster)
        self._lock = threading.Lock()

    def submit(self, run: SweepRun, replays: Replays) -> Future:
        if self.client is None:
            return self.pool.submit(_run_in_process, run, replays)
        return self.pool.submit(finish_run, run, replays, self._keep, self.stop,
                                self.client, self.cluster_workers)

    def _keep(self, out: str, figures: dict[str, Any]) -> None:
        with self._lock:
            self._reports.append((out, figures))

    def as_done(self, futures, report: Report) -> Iterator[Future]:
        """The futures as they end (polling: Ctrl-C reaches this thread at once)."""
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.2)
            for out, figures in self._drain():
                report(out, figures)
            yield from done

    def _drain(self) -> list[tuple[str, dict]]:
        if self.queue is not None:
            found = []
            while not self.queue.empty():
                found.append(self.queue.get())
            return found
        with self._lock:
            found, self._reports = self._reports, []
        return found


@contextmanager
def _runner(count: int, workers: int, scheduler: str | None,
            tls: TlsFiles) -> Iterator[_Runner]:
    with ExitStack() as stack:
        if scheduler is None:
            context = multiprocessing.get_context()
            stop, queue = context.Event(), context.SimpleQueue()
            pool = stack.enter_context(ProcessPoolExecutor(
                min(workers, count), mp_context=context, initializer=_init_process,
                initargs=(stop, queue, os.getpid())))
            yield _Runner(pool, stop, queue)
            return
        from anc_cli.evolve.cluster import connect

        client = stack.enter_context(connect(scheduler, tls=tls))
        threads = max(1, sum(client.nthreads().values()))
        at_once = min(count, threads)  # each run guesses ahead for its share of the threads
        pool = stack.enter_context(ThreadPoolExecutor(at_once))
        yield _Runner(pool, threading.Event(), client=client,
                      cluster_workers=max(1, threads // at_once))


_PROCESS_STOP = None  # in a run's process: the sweep's stop event and report queue
_PROCESS_QUEUE = None


def _init_process(stop, queue, parent: int) -> None:
    """A run's process: Ctrl-C is the sweep's to handle (it sets ``stop``); dies with the
    sweep's process, however that dies."""
    global _PROCESS_STOP, _PROCESS_QUEUE
    _PROCESS_STOP, _PROCESS_QUEUE = stop, queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with(parent)


def _run_in_process(run: SweepRun, replays: Replays) -> dict[str, Any]:
    queue = _PROCESS_QUEUE
    return finish_run(run, replays, lambda out, figures: queue.put((out, figures)),
                      _PROCESS_STOP)
