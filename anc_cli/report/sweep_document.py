"""``anc report`` on a sweep folder: ``report.md``, ``index.html`` and a strip plot of each
measure, every seed a dot and each group's median a bar, from :mod:`anc_cli.report.sweep`."""

from __future__ import annotations

import html
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from anc_cli.atomic import atomic_path, one_writer, write_text
from anc_cli.report.generalisation import HELD_OUT_BAR
from anc_cli.report.sweep import MEASURES, Group, groups, statistics
from anc_cli.report.table import md, verdict
from anc_cli.store.format import ArtefactError

FIGURE = "sweep-measures.png"
DPI = 110
TITLE_CHARS = 46  # a panel title's line, characters: a 3.2-inch panel holds some 48 at 9 pt
SHARES = ("held_out_win_rate", "held_out_fresh_win_rate", "fresh_win_rate", "state3_share")
BARRED = ("held_out_win_rate", "held_out_fresh_win_rate")  # the partners bar is drawn on these


@dataclass
class SweepReport:
    """What ``anc report`` made of a sweep: the statistics and the files."""

    folder: Path
    out: Path
    stats: dict[str, Any]
    figures: dict[str, str]

    def summary(self) -> dict[str, Any]:
        return {"folder": str(self.folder), "out": str(self.out), "sweep": self.stats,
                "figures": self.figures, "files": ["report.md", "index.html",
                                                   *self.figures.values()]}


def build_sweep_report(folder: Path, out: Path) -> SweepReport:
    found = groups(folder)
    if not found:
        raise ArtefactError(folder, "holds no sweep runs (seed-<k>.h5)")
    with one_writer(out, folder=True):  # (InUse: another process writes into ``out``)
        made = SweepReport(folder, out, statistics(found), {"measures": strip_plot(found, out)})
        write_text(out / "report.md", markdown(made))
        write_text(out / "index.html", page(made))
    return made


def strip_plot(found: list[Group], out: Path) -> str:
    """One panel per measure: each group's seeds as dots, its median as a bar (a group whose
    runs are all still under way is left out)."""
    found = [g for g in found if g.seeds] or found
    measures = [m for m in MEASURES if any(g.measure(m).size for g in found)]
    columns = min(3, len(measures))
    rows = -(-len(measures) // columns)
    width = max(3.2, 0.9 * len(found) + 1.5)
    fig = Figure(figsize=(width * columns, 3.0 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
    for ax, measure in zip(axes, measures, strict=False):
        for x, group in enumerate(found):
            values = group.measure(measure)
            if values.size:
                ax.scatter(x + np.linspace(-0.12, 0.12, values.size), values, s=16,
                           alpha=0.7, color=colour(group))
                ax.hlines(np.median(values), x - 0.3, x + 0.3, color="black", linewidth=2)
        ax.set_xticks(range(len(found)), [g.name for g in found], rotation=20, fontsize=8)
        # wrapped: a long name ran past its panel (held-out wave on a 3-column figure)
        ax.set_title(textwrap.fill(MEASURES[measure], TITLE_CHARS), fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        if measure in SHARES:  # on one scale: 0.85 against 1.0 is not a panel's height apart
            ax.set_ylim(-0.04, 1.04)
        if measure in BARRED:
            ax.axhline(HELD_OUT_BAR, color="gold", ls="--", lw=1)
            ax.annotate(f"bar {100 * HELD_OUT_BAR:.0f} %", (0.99, HELD_OUT_BAR), fontsize=7,
                        xycoords=("axes fraction", "data"), ha="right", va="top",
                        color="goldenrod")
    for ax in axes[len(measures):]:
        ax.set_visible(False)
    fig.suptitle("Each seed a dot, each group's median a bar (red: the busy human's "
                 "experiment, high; blue: the passive one's, low)", fontsize=10)
    with atomic_path(out / FIGURE) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)
    return FIGURE


def colour(group: Group) -> str:
    """A group's dots: red for the busy human's experiment (its trace or its set of
    partners), blue for the passive one's."""
    return "tab:red" if group.experiment == "high" else "tab:blue"


def _number(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, list):
        return "[" + ", ".join(_number(v, digits) for v in value) + "]"
    return f"{value:.{digits}g}" if isinstance(value, float) else str(value)


def measure_rows(stats: dict[str, Any]) -> list[list[str]]:
    """group, measure, n, median, IQR, 95 % CI: a row each."""
    return [[name, MEASURES[m], str(d[m]["n"]), _number(d[m]["median"]),
             _number(d[m]["iqr"]), _number(d[m]["ci95"])]
            for name, d in stats["groups"].items() for m in MEASURES if d[m]["n"]]


def verdict_rows(stats: dict[str, Any]) -> list[list[str]]:
    """finding, groups, test, p, A12, seeds holding, verdict: a row each."""
    return [[v["claim"], " vs ".join(v["groups"]), v["test"], _number(v["p_value"]),
             _number(v["a12"]),
             "-" if v["share_holding"] is None else f"{v['share_holding']:.0%} of {v['seeds']}",
             verdict(v["holds"])] for v in stats["verdicts"]]


def comparison_rows(stats: dict[str, Any]) -> list[list[str]]:
    """groups, measure, medians, p, A12, whether they differ: a row each."""
    return [[" vs ".join(c["groups"]), MEASURES[c["measure"]], _number(c["medians"]),
             _number(c["p_value"]), _number(c["a12"]), "differ" if c["differ"] else "alike"]
            for c in stats["comparisons"]]


COMPARISON_HEAD = ["groups", "measure", "medians", "p (Mann-Whitney U)", "A12", "at 5 %"]
MEASURE_HEAD = ["group", "measure", "n", "median", "IQR", "95 % CI of the median"]
VERDICT_HEAD = ["finding", "high vs low", "test", "p", "A12", "seeds it holds for", "verdict"]
NO_PAIR = "No pair of experiments (high and low runs of one setting) to compare."


def markdown(made: SweepReport) -> str:
    waiting = sum(g["unfinished"] for g in made.stats["groups"].values())
    lines = ["# anc report: a sweep", "", f"Runs from `{made.folder}`: "
             f"{len(made.stats['groups'])} groups of seeds"
             + (f"; {waiting} runs still under way, left out." if waiting else "."), "",
             "## The paper's findings across seeds", ""]
    lines += _md_table(VERDICT_HEAD, verdict_rows(made.stats)) or [NO_PAIR, ""]
    comparisons = comparison_rows(made.stats)
    if comparisons:
        lines += ["## Settings compared (groups of one trace side by side)", "",
                  *_md_table(COMPARISON_HEAD, comparisons)]
    lines += ["## Each group's measures", "", *_md_table(MEASURE_HEAD, measure_rows(made.stats)),
              "## Figures", "", f"![measures]({made.figures['measures']})", ""]
    return "\n".join(lines)


def _md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    if not rows:
        return []
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
            *("| " + " | ".join(md(c) for c in row) + " |" for row in rows), ""]


def page(made: SweepReport) -> str:
    e = html.escape

    def table(head: list[str], rows: list[list[str]]) -> str:
        return ("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>"
                + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>"
                          for row in rows) + "</table>")

    verdicts, comparisons = verdict_rows(made.stats), comparison_rows(made.stats)
    found = table(VERDICT_HEAD, verdicts) if verdicts else f"<p>{e(NO_PAIR)}</p>"
    compared = (f"<h2>Settings compared</h2>{table(COMPARISON_HEAD, comparisons)}"
                if comparisons else "")  # as report.md: no empty table without a pair
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>anc report: a sweep</title>
<style>
body {{ font-family: sans-serif; max-width: 1250px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 4px 8px; text-align: left; font-size: 14px; }}
img {{ max-width: 100%; }}
</style></head><body>
<h1>anc report: a sweep</h1>
<p>Runs from <code>{e(str(made.folder))}</code>: {len(made.stats['groups'])} groups of seeds.</p>
<h2>The paper's findings across seeds</h2>{found}
{compared}
<h2>Each group's measures</h2>{table(MEASURE_HEAD, measure_rows(made.stats))}
<h2>Figures</h2><figure><img src='{e(made.figures['measures'])}' alt='measures'></figure>
</body></html>
"""
