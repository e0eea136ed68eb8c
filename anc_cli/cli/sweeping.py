"""``anc sweep``: many ``anc evolve`` runs, over seeds and a grid of settings.

Its evolve options are parsed by ``anc evolve``'s own parser, so a sweep takes every option
``anc evolve`` takes, with the same checks and defaults, and nothing is declared twice.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

import click
import typer

from anc_cli.atomic import one_writer
from anc_cli.cli.app import (
    CliError,
    JsonOption,
    QuietOption,
    TlsCaOption,
    TlsCertOption,
    TlsKeyOption,
    app,
    cores_warning,
    in_panels,
    report_result,
    warn,
    writable,
)
from anc_cli.cli.evolving import PANELS, preset_params, request_of
from anc_cli.cli.render import render_sweep, sweep_progress
from anc_cli.evolve.driver import TlsFiles
from anc_cli.stages.partners import trace_set
from anc_cli.stages.sweep import Replays, parse_grid, parse_seeds, plan, run_sweep

# evolve options a sweep sets itself, per run or for all
SWEEPS_OWN = ("--seed", "--out", "--resume", "--workers", "--scheduler", "--tls-ca-file",
              "--tls-cert", "--tls-key", "--json", "--quiet", "-q")


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
             epilog="Examples: anc sweep --seeds 0-9 --trace traces/low.h5 --preset low "
             "--held-out traces/low/held-out --out-dir sweeps/low ; "
             "anc sweep --seeds 0-2 --trace traces/high.h5 --evaluations 200 --grid "
             "effort-cost=0,0.02 --out-dir sweeps/grid --scheduler tcp://10.0.0.5:8786 ; "
             "anc report sweeps/low (the statistics over the seeds)")
def sweep(
    ctx: typer.Context,
    seeds: Annotated[str, typer.Option("--seeds", help="The runs' seeds: 0-9, 0,3,7 or "
                                       "0-4,10.")],
    out_dir: Annotated[Path, typer.Option("--out-dir", help="Folder of the runs' artefacts "
                                          "(a sub-folder per grid setting).")],
    grid: Annotated[list[str] | None, typer.Option(
        "--grid", help="A setting to vary, NAME=V1,V2 (an anc evolve option's name, such as "
        "effort-cost=0,0.02); give it again for a cross of settings.")] = None,
    held_out: Annotated[list[Path] | None, typer.Option(
        "--held-out", help="Also play each run's best against these traces (files or "
        "folders): the report's held-out wins.")] = None,
    draws: Annotated[int, typer.Option("--draws", min=0, help="Fresh noise draws each run's "
                                       "best is replayed on (the report's fresh wins).")] = 4,
    held_out_draws: Annotated[int, typer.Option(
        "--held-out-draws", min=0, help="Fresh noise draws each run's best plays the "
        "held-out traces on besides the run's own (the report's held-out fresh wins; the "
        "partners' bar asks for 2).")] = 2,
    workers: Annotated[int, typer.Option("--workers", min=1, help="Runs at once on local "
                                         "processes (default: all cores).")]
    = os.cpu_count() or 1,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Run on this Dask cluster instead: a scheduler's address "
        "(tcp://host:8786) or its scheduler file.")] = None,
    tls_ca_file: TlsCaOption = None,
    tls_cert: TlsCertOption = None,
    tls_key: TlsKeyOption = None,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Evolve once per seed (and grid setting) -> DIR/[SETTING/]seed-K.h5, each best replayed
    beside it (seed-K.replay.h5, seed-K.held-out.h5).

    Every option after these is an anc evolve option (see anc evolve --help): the trace(s),
    the budget and the climber's settings, the same for every run. Each run is resumable and
    ends where anc evolve --seed K ends, bit for bit, on any --workers or cluster; running the
    same command again continues unfinished runs and skips finished ones. Then anc report DIR
    gives the statistics over the seeds.
    """
    writable(out_dir, "--out-dir", folder=True)
    base = request_of(_evolve_params(ctx, out_dir), "anc sweep")
    if scheduler is None:
        warn(cores_warning(workers))
    try:
        runs = plan(base, parse_seeds(seeds), parse_grid(grid or []), out_dir)
    except ValueError as err:
        raise CliError(f"anc sweep: {err}") from None
    tls = TlsFiles(tls_ca_file, tls_cert, tls_key)
    replays = Replays(draws, trace_set(held_out) if held_out else (), held_out_draws)
    with one_writer(out_dir, folder=True), sweep_progress(quiet, len(runs)) as progress:
        summary = run_sweep(runs, replays, workers, scheduler, progress, tls)
    warn([w for result in summary["results"] for w in result.get("warnings", [])])
    summary["out_dir"] = str(out_dir)
    if as_json or quiet:
        report_result(summary, as_json, quiet)
    else:
        render_sweep(summary)


def forwarded_options() -> str:
    """anc evolve's options a sweep gives every run, by anc evolve's help panels (for
    ``--help``: a sweep's own parser does not declare them)."""
    lines = []
    for panel, flags in PANELS.items():
        given = [flag for flag in flags if flag not in SWEEPS_OWN]
        if given:
            lines.append(f"{panel}: {', '.join(given)}")
    return "; ".join(lines)


sweep.__doc__ += f"""
    anc evolve's options, the same for every run: {forwarded_options()}.
    """

in_panels("sweep", {"Compute": ("--workers", "--scheduler", "--tls-ca-file", "--tls-cert",
                                 "--tls-key")})


def _evolve_params(ctx: typer.Context, out_dir: Path) -> dict[str, Any]:
    """The evolve options among the sweep's own, parsed by ``anc evolve``'s parser."""
    own = [arg for arg in ctx.args if arg.split("=")[0] in SWEEPS_OWN]
    if own:
        raise CliError(f"anc sweep: {own[0]} is the sweep's to set (see anc sweep --help)")
    evolve = ctx.parent.command.get_command(ctx.parent, "evolve")
    try:
        parsed = evolve.make_context("anc sweep", [*ctx.args, "--out", str(out_dir)],
                                     parent=ctx.parent)
    except click.UsageError as err:
        raise CliError(f"anc sweep: {err.format_message()}") from None
    return preset_params(parsed, "anc sweep")
