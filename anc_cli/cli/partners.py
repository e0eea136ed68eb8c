"""``anc replay`` against a set of traces: play them all, print or write the win rate."""

from __future__ import annotations

from pathlib import Path

from anc_cli.cli.app import report_result
from anc_cli.cli.render import render_partners, stage_progress
from anc_cli.stages.partners import play_set, set_inputs
from anc_cli.store.partners import write_partners


def replay_set(traces: tuple[Path, ...], artefact: Path | None, baseline: str | None,
               weights_dir: Path | None, draws: int, out: Path | None, as_json: bool,
               quiet: bool, accepted: int | None = None) -> None:
    """Play an evolved robot (``artefact``) or ``baseline`` against ``traces`` (the replay
    command has checked the options), write the partners artefact to ``out`` if given, and
    print the result."""
    with stage_progress(quiet) as progress:
        summary = play_set(traces, artefact, baseline, weights_dir, draws,
                           on_trace=lambda k: progress("traces", k, len(traces)),
                           accepted=accepted)
    if out is not None:
        write_partners(out, summary, set_inputs(traces, artefact))
    if as_json or quiet:
        report_result(summary, as_json, quiet)
    else:
        render_partners(summary)
