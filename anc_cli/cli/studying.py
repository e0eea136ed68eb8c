"""``anc study status`` and ``anc study export``: a study's record (``anc serve --study``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from anc_cli.cli.app import JsonOption, QuietOption, app, report_result, writable

study_app = typer.Typer(help="A study run with anc serve --study: its record and its games.",
                        no_args_is_help=True)
app.add_typer(study_app, name="study")


@study_app.command("status", epilog="Examples: anc study status traces/study ; anc study "
                   "status traces/study --json")
def status(
    folder: Annotated[Path, typer.Argument(help="The study's folder (anc serve --study ... "
                                           "--out-dir FOLDER).")],
    as_json: JsonOption = False,
) -> None:
    """Say what a study's record holds: participants, sessions, and the games and their
    outcomes by condition and by participant; the learning curves (each game's outcome, the
    ball's top height, the robot's wave amount and version), games to competence, the
    waits between games and the test between conditions."""
    from anc_cli.cli.render import render_study
    from anc_cli.report.learning import learning_curves
    from anc_cli.store.study import status as study_status

    record = study_status(folder)
    record["learning"] = learning_curves(folder, record)
    if as_json:
        report_result(record, True, False)
    else:
        render_study(record)


@study_app.command("export", epilog="Examples: anc study export traces/study --out "
                   "traces/people ; then anc evolve --trace traces/people/passive/train ... and "
                   "anc replay RUN --trace traces/people/passive/held-out")
def export(
    folder: Annotated[Path, typer.Argument(help="The study's folder.")],
    out: Annotated[Path, typer.Option("--out", help="Folder of the sets: "
                                      "<condition>/train/ and <condition>/held-out/.")],
    held_out_every: Annotated[int | None, typer.Option(
        "--held-out-every", min=2, help="Every k-th participant's games are held out "
        "(default: the study file's).")] = None,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Write each finished game of a study into a folder per condition, split into train/ and
    held-out/ by participant (a participant's games all in one split), for anc evolve --trace
    and anc replay --trace."""
    from anc_cli.store.study import export as study_export
    from anc_cli.store.study import held_out_every_of

    writable(out, "--out", folder=True)
    every = held_out_every or held_out_every_of(folder)
    report_result(study_export(folder, folder, out, every), as_json, quiet)
