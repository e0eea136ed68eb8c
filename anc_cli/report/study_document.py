"""``anc report`` on a study's folder (``anc serve --study``): its games and outcomes by
condition and by participant, as ``report.md``, ``index.html`` and one figure."""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from anc_cli.atomic import atomic_path, one_writer, write_text  # noqa: E402
from anc_cli.store.study import DATABASE, status  # noqa: E402

FIGURE = "study-outcomes.png"
OUTCOMES = (("won", "#1a7f37"), ("undecided", "#b0a89a"), ("lost", "#cf222e"))


def is_study(folder: Path) -> bool:
    return (folder / DATABASE).is_file()


@dataclass
class StudyReport:
    folder: Path
    out: Path
    record: dict[str, Any]

    def summary(self) -> dict[str, Any]:
        return {"folder": str(self.folder), "out": str(self.out), "study": self.record,
                "files": ["report.md", "index.html", FIGURE]}


def build_study_report(folder: Path, out: Path) -> StudyReport:
    """The report of the study recorded in ``folder``, written into ``out``."""
    made = StudyReport(folder, out, status(folder))
    with one_writer(out, folder=True):
        _figure(made.record, out)
        write_text(out / "report.md", markdown(made))
        write_text(out / "index.html", page(made))
    return made


def _figure(record: dict[str, Any], out: Path) -> None:
    """Each condition's games, stacked by outcome."""
    conditions = sorted(record["conditions"])
    fig, axis = plt.subplots(figsize=(5.5, 3.2))
    bottom = [0] * len(conditions)
    for outcome, colour in OUTCOMES:
        counts = [record["conditions"][c].get(outcome, 0) for c in conditions]
        axis.bar(conditions, counts, bottom=bottom, color=colour, label=outcome)
        bottom = [b + n for b, n in zip(bottom, counts, strict=True)]
    axis.set(ylabel="games", title=f"{record['participants']} participants, "
                                    f"{record['games']} games")
    axis.legend(frameon=False)
    fig.tight_layout()
    with atomic_path(out / FIGURE) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def _condition_rows(record: dict[str, Any]) -> list[list[str]]:
    rows = []
    for name, tally in sorted(record["conditions"].items()):
        rate = tally["won"] / tally["finished"] if tally["finished"] else 0.0
        rows.append([name, str(tally["games"]), str(tally["finished"]), str(tally["won"]),
                     str(tally["lost"]), str(tally["undecided"]), f"{rate:.0%}"])
    return rows


def _participant_rows(record: dict[str, Any]) -> list[list[str]]:
    rows = []
    for participant in record["by_participant"]:
        games = ", ".join(f"{g['condition']} {g['game']}: {g['outcome'] or 'undecided'}"
                          + ("" if g["finished"] else " (unfinished)")
                          for g in participant["games"])
        rows.append([str(participant["number"]), participant["id"],
                     " → ".join(participant["order"]), games or "-"])
    return rows


CONDITION_HEAD = ["condition", "games", "finished", "won", "lost", "undecided", "won share"]
PARTICIPANT_HEAD = ["number", "participant", "order", "games"]


def markdown(made: StudyReport) -> str:
    record = made.record
    lines = ["# anc report: a study", "",
             f"The record in `{made.folder}`: {record['participants']} participants, "
             f"{record['sessions']} sessions, {record['games']} games.", "",
             "## By condition", "", _md_table(CONDITION_HEAD, _condition_rows(record)), "",
             f"![games by condition]({FIGURE})", "", "## By participant", "",
             _md_table(PARTICIPANT_HEAD, _participant_rows(record)), ""]
    return "\n".join(lines)


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def _html_table(head: list[str], rows: list[list[str]]) -> str:
    e = html.escape
    cells = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in rows)
    return ("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + f"</tr>{cells}"
            "</table>")


def page(made: StudyReport) -> str:
    record, e = made.record, html.escape
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>anc report: a study</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 4px 8px; text-align: left; font-size: 14px; }}
</style></head><body>
<h1>anc report: a study</h1>
<p>The record in <code>{e(str(made.folder))}</code>: {record['participants']} participants,
{record['sessions']} sessions, {record['games']} games.</p>
<h2>By condition</h2>{_html_table(CONDITION_HEAD, _condition_rows(record))}
<img src="{FIGURE}" alt="games by condition">
<h2>By participant</h2>{_html_table(PARTICIPANT_HEAD, _participant_rows(record))}
</body></html>
"""
