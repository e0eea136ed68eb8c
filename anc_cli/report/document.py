"""``report.md`` and ``index.html`` from the collected numbers and the drawn figures."""

from __future__ import annotations

import html
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from anc_cli.atomic import atomic_path, one_writer, write_text
from anc_cli.report import generalisation
from anc_cli.report.collect import Collection, collect
from anc_cli.report.figures import FIGURES, draw_all
from anc_cli.report.findings import Finding, experiment_rows, findings
from anc_cli.report.table import COLUMNS, cell, md, verdict
from anc_cli.stages.verdict import below_bar, training_line


@dataclass
class Report:
    """What ``anc report`` made: the numbers, the findings and the files."""

    folder: Path
    out: Path
    experiments: list[dict[str, Any]]
    findings: list[Finding]
    generalisation: list[dict[str, Any]]
    figures: dict[str, str]  # key -> PNG name in ``out``
    animations: dict[str, str]  # trace stem -> GIF name in ``out``
    below_bar: list[str]  # "<run>: won 0 of 12 training partners: below the bar", each run

    def summary(self) -> dict[str, Any]:
        return {"folder": str(self.folder), "out": str(self.out),
                "experiments": self.experiments,
                "findings": [asdict(f) for f in self.findings],
                "generalisation": self.generalisation, "below_bar": self.below_bar,
                "figures": self.figures, "animations": self.animations,
                "files": ["report.md", "index.html", *self.figures.values(),
                          *self.animations.values()]}


def build_report(folder: os.PathLike | str, out: os.PathLike | str) -> Report:
    """Collect ``folder``'s artefacts, draw the figures into ``out``, write both documents
    (:class:`anc_cli.atomic.InUse` when another process is writing into ``out``)."""
    found = collect(folder)
    out = Path(out)
    with one_writer(out, folder=True):
        report = Report(Path(folder), out, experiment_rows(found), findings(found),
                        generalisation.rows(found), draw_all(found, out),
                        copy_animations(found, out), runs_below_bar(found))
        write_text(out / "report.md", markdown(report, found))
        write_text(out / "index.html", page(report, found))
    return report


def runs_below_bar(found: Collection) -> list[str]:
    """Each evolution run whose best robot wins less than the bar of its training partners
    (:mod:`anc_cli.stages.verdict`), as ``<file>: won 0 of 12 training partners: below the
    bar``: the runs' own summaries (a run of before they said so, by its partner wins)."""
    runs = sorted([*found.evolutions.values(), *found.pool_runs], key=lambda a: str(a.path))
    lines = []
    for run in runs:
        wins, partners = run.summary.get("partner_wins"), run.summary.get("partners")
        if wins is not None and partners is not None and below_bar(int(wins), int(partners)):
            lines.append(f"{run.path.name}: {training_line(int(wins), int(partners))}")
    return lines


def copy_animations(found: Collection, out: Path) -> dict[str, str]:
    """Copy each evolved replay's GIF (``replay-X.gif`` beside ``replay-X.h5``) into ``out``."""
    copied = {}
    for trace in found.experiments:
        replay = found.evolved_replay(trace)
        gif = replay.artefact.path.with_suffix(".gif") if replay is not None else None
        if gif is not None and gif.is_file():
            with atomic_path(out / gif.name) as tmp:
                shutil.copyfile(gif, tmp)
            copied[trace] = gif.name
    return copied


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    return [c for c in COLUMNS if any(c in row for row in rows)]


def markdown(report: Report, found: Collection) -> str:
    """The report as Markdown (figures as relative image links)."""
    lines = ["# anc report", "", f"Artefacts from `{report.folder}`: {len(found.nets)} nets, "
             f"{len(found.evolutions)} evolution runs, "
             f"{sum(len(v) for v in found.replays.values())} replays.", ""]
    if report.below_bar:
        lines += ["## Runs below the bar", "", *[f"- **{md(line)}**" for line in report.below_bar],
                  ""]
    lines += ["## Experiments", ""]
    columns = _columns(report.experiments)
    lines += ["| " + " | ".join(md(COLUMNS[c]) for c in columns) + " |",
              "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(row.get(c)) for c in columns) + " |"
              for row in report.experiments]
    lines += ["", "## The paper's findings", "", "| finding | measured here | verdict |",
              "|---|---|---|"]
    lines += [f"| {md(f.claim)} | {md(f.measured)} | {verdict(f.holds)} |"
              for f in report.findings]
    lines += ["", *generalisation.markdown_table(report.generalisation), "## Figures", ""]
    for key, name in report.figures.items():
        lines += [f"### {FIGURES[key][0]}", "", f"![{FIGURES[key][0]}]({name})", ""]
    for trace, name in report.animations.items():
        lines += [f"### The evolved robot on the {trace} trace", "", f"![{trace}]({name})", ""]
    return "\n".join(lines)


def page(report: Report, found: Collection) -> str:
    """The report as one HTML page (figures as relative <img> links)."""
    e = html.escape
    columns = _columns(report.experiments)
    head = "".join(f"<th>{e(COLUMNS[c])}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{e(cell(row.get(c)))}</td>" for c in columns)
                   + "</tr>" for row in report.experiments)
    finding_rows = "".join(
        f"<tr class='{verdict(f.holds).replace(' ', '-')}'><td>{e(f.claim)}</td>"
        f"<td>{e(f.measured)}</td><td>{e(verdict(f.holds))}</td></tr>"
        for f in report.findings)
    figures = "".join(f"<figure><img src='{e(name)}' alt='{e(FIGURES[key][0])}'>"
                      f"<figcaption>{e(FIGURES[key][0])}</figcaption></figure>"
                      for key, name in report.figures.items())
    figures += "".join(f"<figure><img src='{e(name)}' alt='{e(trace)} replay'>"
                       f"<figcaption>The evolved robot on the {e(trace)} trace</figcaption>"
                       "</figure>" for trace, name in report.animations.items())
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>anc report</title>
<style>
body {{ font-family: sans-serif; max-width: 1250px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 4px 8px; text-align: left; font-size: 14px; }}
tr.reproduced td:last-child {{ color: #070; }} tr.not-reproduced td:last-child {{ color: #a00; }}
ul.below-bar {{ color: #a00; font-weight: bold; }}
figure {{ margin: 1.5em 0; }} img {{ max-width: 100%; }} figcaption {{ color: #555; }}
</style></head><body>
<h1>anc report</h1>
<p>Artefacts from <code>{e(str(report.folder))}</code>: {len(found.nets)} nets,
{len(found.evolutions)} evolution runs, {sum(len(v) for v in found.replays.values())} replays.</p>
{_below_bar_html(report.below_bar)}<h2>Experiments</h2><table><tr>{head}</tr>{body}</table>
<h2>The paper's findings</h2>
<table><tr><th>finding</th><th>measured here</th><th>verdict</th></tr>{finding_rows}</table>
{_generalisation_html(report.generalisation)}
<h2>Figures</h2>{figures}
</body></html>
"""


def _below_bar_html(lines: list[str]) -> str:
    """The runs below the bar, in red, before everything else (nothing when there are none)."""
    if not lines:
        return ""
    items = "".join(f"<li>{html.escape(line)}</li>" for line in lines)
    return f"<h2>Runs below the bar</h2><ul class='below-bar'>{items}</ul>\n"


def _generalisation_html(table: list[dict[str, Any]]) -> str:
    """The generalisation table as HTML (nothing without rows)."""
    if not table:
        return ""
    e = html.escape
    body = "".join(
        f"<tr><td>{e(r['set'])}</td><td>{e(r['robot'])}</td><td>{r['wins']} of {r['traces']}"
        f"</td><td>{r['win_rate']:.0%}</td><td>"
        + (f"{r['fresh_wins']} of {r['fresh_draws'] * r['traces']} ({r['fresh_win_rate']:.0%})"
           if "fresh_draws" in r else "") + "</td></tr>" for r in table)
    return ("<h2>Generalisation: partners never met</h2><table><tr><th>set of traces</th>"
            "<th>robot</th><th>won</th><th>win rate</th><th>won on fresh noise</th></tr>"
            f"{body}</table>")
