"""Rich renderings for the CLI (stdout tables); the library itself never imports rich."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
)
from rich.table import Table

from anc_cli.report.table import COLUMNS, cell, verdict

stdout = Console(highlight=False, soft_wrap=True)
stderr = Console(stderr=True, highlight=False)


def render_info(description: dict[str, Any]) -> None:
    """Print what ``anc info`` knows of one artefact: header, provenance, summary, datasets."""
    d = description
    stdout.print(f"[bold]{d['path']}[/bold]: {d['kind']} artefact, schema {d['schema']}, "
                 f"anc {d['anc_version']}, created {d['created_utc']}, seed {d['seed']}")
    if d["summary"]:
        summary = dict(d["summary"])
        bars = summary.pop("bars", None)
        stdout.print(_key_values("summary", _flat(summary)))
        if bars:
            stdout.print(_bars_table("bars", {"": bars}))
    if d["inputs"]:
        table = Table(title="inputs", title_justify="left")
        for column in ("kind", "path", "sha256", "status"):
            table.add_column(column)
        for ref in d["inputs"]:
            table.add_row(ref["kind"], ref["path"], ref["sha256"][:12], ref["status"])
        stdout.print(table)
    stdout.print(_datasets(d["datasets"]))
    if d.get("builds"):
        stdout.print(_key_values("builds (what wrote it)", d["builds"]))
    if "world_differences" in d:
        stdout.print(_key_values("world: its differences from the shipped one",
                                 d["world_differences"] or {"(none)": "the shipped world"}))
    if d["meta"]:
        stdout.print(_key_values("meta", d["meta"]))
    stdout.print("[bold]config[/bold] " + json.dumps(d["config"], sort_keys=True))


def render_summary(summary: dict[str, Any]) -> None:
    """A command's result as a two-column table."""
    stdout.print(_key_values("result", _flat(summary)))


def render_verdict(out: Path, summary: dict[str, Any]) -> None:
    """An evolution's last line: how many of its training partners its robot wins, in red
    when that is below the bar (``summary["training"]``, :mod:`anc_cli.stages.verdict`)."""
    if "training" in summary:
        colour = "red" if summary.get("below_bar") else "green"
        stdout.print(f"{out}: [{colour}]{summary['training']}[/]", highlight=False)


def render_partners(summary: dict[str, Any]) -> None:
    """A robot against a set of traces: one row per trace, then the wins and win rates. The
    traces of one folder go by their file names, the folder in the title (a long path folded
    across a narrow table would split the names)."""
    folders = {str(Path(game["trace"]).parent) for game in summary["games"]}
    where = f" in {folders.pop()}" if len(folders) == 1 else ""
    table = Table(title=f"{summary['controller']} against {summary['traces']} traces{where}",
                  title_justify="left")
    fresh = "fresh_draws" in summary
    for column in ("trace", "release tick", "outcome", "rise, m", "wave activity",
                   *(("fresh wins",) if fresh else ())):
        table.add_column(column, overflow="fold")
    for game in summary["games"]:
        colour = {"won": "green", "lost": "red"}.get(game["outcome"], "yellow")
        table.add_row(Path(game["trace"]).name if where else game["trace"],
                      cell(game["release_tick"]),
                      f"[{colour}]{game['outcome'] or 'held'}[/]", f"{game['rise_m']:.3f}",
                      f"{game['wave_activity']:.3f}",
                      *((f"{game['fresh_wins']}/{summary['fresh_draws']}",) if fresh else ()))
    stdout.print(table)
    line = f"won {summary['wins']} of {summary['traces']} ({summary['win_rate']:.0%})"
    if fresh:
        line += (f"; on fresh noise {summary['fresh_wins']} of "
                 f"{summary['fresh_draws'] * summary['traces']} ({summary['fresh_win_rate']:.0%})")
    stdout.print(line)


def render_pretrain(results: dict[str, dict[str, Any]]) -> None:
    """Every pretrained net's bars (value, bar, met) and the time it took."""
    stdout.print(_bars_table("pretrain", {name: r["bars"] for name, r in results.items()},
                             {name: r["seconds"] for name, r in results.items()}))


def render_report(summary: dict[str, Any]) -> None:
    """The experiments and the paper's findings as tables, then where the report went."""
    rows = summary["experiments"]
    columns = [c for c in COLUMNS if c != "experiment" and any(c in row for row in rows)]
    table = Table(title="experiments", title_justify="left")
    for column in ("trace", *columns):
        table.add_column(COLUMNS.get(column, column), overflow="fold")
    for row in rows:
        table.add_row(row["trace"], *(cell(row.get(c)) for c in columns))
    stdout.print(table)
    verdicts = Table(title="the paper's findings", title_justify="left")
    for column in ("finding", "measured here", "verdict"):
        verdicts.add_column(column, overflow="fold")
    colour = {True: "green", False: "red", None: "yellow"}
    for f in summary["findings"]:
        verdicts.add_row(f["claim"], f["measured"],
                         f"[{colour[f['holds']]}]{verdict(f['holds'])}[/]")
    stdout.print(verdicts)
    stdout.print(f"report: {summary['out']}/index.html and report.md, "
                 f"{len(summary['figures'])} figures")
    for line in summary.get("below_bar", []):  # last: make all's output ends with them
        stdout.print(f"[red]{line}[/]", highlight=False)


def render_sweep_report(summary: dict[str, Any]) -> None:
    """A sweep's verdicts across seeds as a table, then where the report went."""
    from anc_cli.report.sweep_document import VERDICT_HEAD, verdict_rows

    table = Table(title="the paper's findings across seeds", title_justify="left")
    for column in VERDICT_HEAD:
        table.add_column(column, overflow="fold")
    for row in verdict_rows(summary["sweep"]):
        table.add_row(*row)
    stdout.print(table)
    stdout.print(f"report: {summary['out']}/index.html and report.md "
                 f"({len(summary['sweep']['groups'])} groups)")


class StageProgress:
    """Progress of named stages, as ``progress(stage, done, total)``; ``finish(stage)`` fills
    a stage's bar (a net that converged before its iteration budget)."""

    def __init__(self, progress: Progress | None) -> None:
        self._progress = progress
        self._tasks: dict[str, Any] = {}

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self._progress is None:
            return
        if stage not in self._tasks:
            self._tasks[stage] = self._progress.add_task(stage, total=total)
        self._progress.update(self._tasks[stage], completed=done, total=total)

    def finish(self, stage: str) -> None:
        if self._progress is not None and stage in self._tasks:
            task = self._tasks[stage]
            self._progress.update(task, completed=self._progress.tasks[task].total)


@contextmanager
def stage_progress(quiet: bool) -> Iterator[StageProgress]:
    """Rich progress bars on stderr, one per stage (none with ``quiet``)."""
    if quiet:
        yield StageProgress(None)
        return
    columns = (TextColumn("{task.description:>9}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn())
    with Progress(*columns, console=stderr) as progress:
        yield StageProgress(progress)


class EvolveProgress:
    """One bar for an evolution run: evaluations, accepted, best fitness, evaluations/s."""

    def __init__(self, progress: Progress | None, total: int | None) -> None:
        self._progress = progress
        self._task = None if progress is None else progress.add_task(
            "evolve", total=total, accepted=0, best=0.0, rate=0.0)
        self._began: tuple[float, int] | None = None

    def __call__(self, state: Any, elapsed_s: float) -> None:
        if self._progress is None:
            return
        self._progress.start()  # at the first generation (a no-op after): see _bar
        if self._began is None:
            self._began = (elapsed_s, state.evaluations)
        spent = max(elapsed_s - self._began[0], 1e-9)
        rate = (state.evaluations - self._began[1]) / spent
        self._progress.update(self._task, completed=state.evaluations, accepted=state.accepted,
                              best=state.best().fitness, rate=rate)


@contextmanager
def _bar(quiet: bool, columns: tuple, make: Callable[[Progress | None], Any]) -> Iterator[Any]:
    """``make(progress)``: a command's progress callback over a rich bar on stderr (``make
    (None)`` with ``quiet``). The callback starts the bar at its first update, so a command
    refused before its work (a bad input) prints its one line and nothing else."""
    if quiet:
        yield make(None)
        return
    progress = Progress(*columns, console=stderr)
    try:
        yield make(progress)
    finally:
        progress.stop()


def evolve_progress(quiet: bool, total: int | None):
    """A rich bar on stderr for ``anc evolve`` (none with ``quiet``): an EvolveProgress."""
    columns = (TextColumn("evolve"), BarColumn(), MofNCompleteColumn(),
               TextColumn("accepted {task.fields[accepted]}  best {task.fields[best]:.4f} m  "
                          "{task.fields[rate]:.2f} eval/s"), TimeElapsedColumn())
    return _bar(quiet, columns, lambda progress: EvolveProgress(progress, total))


def render_sweep(summary: dict[str, Any]) -> None:
    """A sweep's runs, a row each, and how many were run now and skipped."""
    table = Table(title=f"sweep {summary['out_dir']}: {summary['finished_now']} run now, "
                        f"{summary['skipped']} finished before", title_justify="left")
    columns = {"setting": "setting", "seed": "seed", "status": "was", "evaluations": "evals",
               "best_fitness": "best m", "won": "won", "first_win_evaluation": "1st win",
               "fresh_wins": "fresh wins", "held_out_win_rate": "held-out",
               "held_out_fresh_win_rate": "held-out fresh"}
    for column, heading in columns.items():
        table.add_column(heading, justify="left" if column in ("setting", "status")
                         else "right")
    for run in summary["results"]:
        table.add_row(*(cell(run.get(column) if run.get(column) != "" else None)
                        for column in columns))
    stdout.print(table)


class SweepProgress:
    """One bar for a sweep: runs finished, the evaluations of the runs under way and done,
    and the best fitness so far."""

    def __init__(self, progress: Progress | None, total: int) -> None:
        self._progress = progress
        self._task = None if progress is None else progress.add_task(
            "sweep", total=total, evaluations=0, best=float("nan"))
        self._evaluations: dict[str, int] = {}
        self._best: dict[str, float] = {}
        self._done = 0

    def __call__(self, out: str, figures: dict[str, Any]) -> None:
        self._evaluations[out] = figures["evaluations"]
        self._best[out] = figures["best_fitness"]
        self._done += bool(figures.get("done"))
        if self._progress is not None:
            self._progress.start()  # at the first report (a no-op after): see _bar
            self._progress.update(self._task, completed=self._done,
                                  evaluations=sum(self._evaluations.values()),
                                  best=max(self._best.values()))


def sweep_progress(quiet: bool, total: int):
    """A rich bar on stderr for ``anc sweep`` (none with ``quiet``): a SweepProgress."""
    columns = (TextColumn("runs"), BarColumn(), MofNCompleteColumn(),
               TextColumn("evaluations {task.fields[evaluations]}  "
                          "best {task.fields[best]:.4f} m"), TimeElapsedColumn())
    return _bar(quiet, columns, lambda progress: SweepProgress(progress, total))


def _flat(values: dict[str, Any]) -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    return flat


def _bars_table(title: str, bars_by_net: dict[str, dict[str, Any]],
                seconds: dict[str, float] | None = None) -> Table:
    table = Table(title=title, title_justify="left")
    for column in ("net", "bar", "measured", "needed", "met"):
        table.add_column(column)
    if seconds is not None:
        table.add_column("seconds", justify="right")
    for net, bars in bars_by_net.items():
        for name, bar in bars.items():
            sign = ">=" if bar["at_least"] else "<="
            row = [net, name, f"{bar['value']:.6g}", f"{sign} {bar['threshold']:g}",
                   "yes" if bar["met"] else "[red]NO[/red]"]
            if seconds is not None:
                row.append(f"{seconds[net]:.1f}")
            table.add_row(*row)
    return table


def _key_values(title: str, values: dict[str, Any]) -> Table:
    table = Table(title=title, title_justify="left", show_header=False)
    table.add_column("key", style="bold")
    table.add_column("value")
    for key, value in values.items():
        table.add_row(key, _short(value))
    return table


def _datasets(datasets: dict[str, Any]) -> Table:
    table = Table(title="datasets", title_justify="left")
    for column in ("name", "shape", "dtype"):
        table.add_column(column)
    for name, spec in datasets.items():
        table.add_row(name, "×".join(map(str, spec["shape"])) or "scalar", spec["dtype"])
    return table


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    text = json.dumps(value) if not isinstance(value, str) else value
    return text if len(text) <= 120 else text[:117] + "..."


def render_study(record: dict[str, Any]) -> None:
    """A study's record (anc study status, anc report on a study): by condition, by
    participant."""
    table = Table(title=f"{record['participants']} participants, {record['sessions']} "
                        f"sessions, {record['games']} games", title_justify="left")
    for column in ("condition", "games", "finished", "won", "lost", "undecided"):
        table.add_column(column)
    for name, tally in sorted(record["conditions"].items()):
        table.add_row(name, *(str(tally[k]) for k in ("games", "finished", "won", "lost",
                                                       "undecided")))
    stdout.print(table)
    people = Table(title="by participant", title_justify="left")
    for column in ("number", "participant", "order", "games"):
        people.add_column(column, overflow="fold")
    for participant in record["by_participant"]:
        games = ", ".join(f"{g['condition']} {g['game']}: {g['outcome'] or 'undecided'}"
                          for g in participant["games"])
        people.add_row(str(participant["number"]), participant["id"],
                       " → ".join(participant["order"]), games or "-")
    stdout.print(people)
    if record.get("learning"):
        render_learning(record["learning"])
    if record.get("answers"):
        asked = Table(title="questions (rated 1-7)", title_justify="left")
        for column in ("condition", "question", "answers", "mean", "median"):
            asked.add_column(column, overflow="fold")
        for condition, items in sorted(record["answers"].items()):
            for item in items:
                asked.add_row(condition, item["question"], str(item["n"]),
                              f"{item['mean']:.2f}", f"{item['median']:g}")
        stdout.print(asked)


def render_learning(learning: dict[str, Any]) -> None:
    """A study's learning curves: by condition, then each participant's games."""
    table = Table(title="learning, by condition (competence: 4 of 5 games won in a row)",
                  title_justify="left")
    for column in ("condition", "robot", "participants", "competent", "games before it",
                   "won by game", "wait p50/p95 s", "mutants a game"):
        table.add_column(column)
    for name, s in sorted(learning["by_condition"].items()):
        waits = s["wait_s"]
        table.add_row(name, "learning" if s["learns"] else "frozen", str(s["participants"]),
                      str(s["competent"]), "-" if s["games_to_competence_median"] is None
                      else f"{s['games_to_competence_median']:g}",
                      " ".join(f"{w:.1f}" for w in s["won_by_game"] if w is not None),
                      "-" if waits is None else f"{waits['p50']:.1f}/{waits['p95']:.1f}",
                      "-" if s["evaluations_per_game"] is None
                      else f"{s['evaluations_per_game']:g}")
    stdout.print(table)
    for test in learning["tests"]:
        stdout.print(f"{' vs '.join(test['conditions'])}: {test['measure']}, {test['test']} "
                     f"p = {test['p_value']:.3g}, A12 = {test['a12']:.2f}")
