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
from anc_cli.report.learning import learning_curves  # noqa: E402
from anc_cli.store.study import DATABASE, status  # noqa: E402

FIGURE = "study-outcomes.png"
CURVES = "study-learning.png"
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
                "files": ["report.md", "index.html", FIGURE, CURVES]}


def build_study_report(folder: Path, out: Path) -> StudyReport:
    """The report of the study recorded in ``folder``, written into ``out``."""
    record = status(folder)
    record["learning"] = learning_curves(folder, record)
    made = StudyReport(folder, out, record)
    with one_writer(out, folder=True):
        _figure(made.record, out)
        _curves_figure(made.record["learning"], out)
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


def _curves_figure(learning: dict[str, Any], out: Path) -> None:
    """Per condition, the share of participants who won each game and the ball's mean top
    height, against the game's number; thin lines: each participant's top height."""
    fig, (won_axis, height_axis) = plt.subplots(1, 2, figsize=(9, 3.4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (name, summary) in enumerate(sorted(learning["by_condition"].items())):
        colour = colours[k % len(colours)]
        label = f"{name} ({'learning' if summary['learns'] else 'frozen'}, "\
                f"{summary['participants']} participants)"
        games = range(1, len(summary["won_by_game"]) + 1)
        won_axis.plot(games, summary["won_by_game"], "o-", color=colour, label=label)
        height_axis.plot(games, summary["top_height_by_game"], "o-", color=colour)
        for curve in learning["by_participant"]:
            if curve["condition"] == name:
                height_axis.plot([p["game"] for p in curve["games"]],
                                 [p["top_height_m"] for p in curve["games"]], "-",
                                 color=colour, alpha=0.25, linewidth=1)
    won_axis.set(xlabel="game", ylabel="share won", ylim=(-0.05, 1.05),
                 title="games won, by game number")
    height_axis.set(xlabel="game", ylabel="ball's top height (m)",
                    title="ball's top height, by game number")
    won_axis.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    with atomic_path(out / CURVES) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def _learning_rows(record: dict[str, Any]) -> list[list[str]]:
    rows = []
    for name, s in sorted(record["learning"]["by_condition"].items()):
        waits, median, spent = s["wait_s"], s["games_to_competence_median"], \
            s["evaluations_per_game"]
        wait = "-" if waits is None else f"{waits['p50']:.1f} / {waits['p95']:.1f}"
        rows.append([name, "learning" if s["learns"] else "frozen", str(s["participants"]),
                     f"{s['competent']} of {s['participants']}",
                     "-" if median is None else f"{median:g}", wait,
                     "-" if spent is None else f"{spent:g}"])
    return rows


def _curve_rows(record: dict[str, Any]) -> list[list[str]]:
    rows = []
    for curve in record["learning"]["by_participant"]:
        games = " ".join("W" if p["won"] else "l" if p["outcome"] == "lost" else "."
                         for p in curve["games"])
        robots = " ".join("-" if p["robot"] is None else str(p["robot"]) for p in curve["games"])
        reached = curve["games_to_competence"]
        rows.append([curve["participant"], curve["condition"], games, robots,
                     "-" if reached is None else str(reached)])
    return rows


def _test_rows(record: dict[str, Any]) -> list[list[str]]:
    return [[" vs ".join(t["conditions"]), t["measure"], t["test"], f"{t['p_value']:.3g}",
             f"{t['a12']:.2f}", " and ".join(map(str, t["n"]))]
            for t in record["learning"]["tests"]]


def _answer_rows(record: dict[str, Any]) -> list[list[str]]:
    return [[condition, item["question"], str(item["n"]), f"{item['mean']:.2f}",
             f"{item['median']:g}"]
            for condition, items in sorted(record.get("answers", {}).items())
            for item in items]


ANSWER_HEAD = ["condition", "question (1-7)", "answers", "mean", "median"]
LEARNING_HEAD = ["condition", "robot", "participants", "competent", "games to competence "
                 "(median)", "wait p50 / p95 (s)", "mutants a game"]
CURVE_HEAD = ["participant", "condition", "games (W won, l lost, . undecided)",
              "robot versions", "games to competence"]
TEST_HEAD = ["conditions", "measure", "test", "p", "A12", "participants"]
LEARNING_NOTE = ("Games to competence: the games played before the first five in a row of "
                 "which four are won. Robot versions: 0 is the start robot, each later one "
                 "learnt from the participant's games before it.")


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
             _md_table(PARTICIPANT_HEAD, _participant_rows(record)), "",
             "## Learning curves", "", LEARNING_NOTE, "",
             _md_table(LEARNING_HEAD, _learning_rows(record)), "",
             f"![learning curves]({CURVES})", "",
             _md_table(CURVE_HEAD, _curve_rows(record)), ""]
    if record["learning"]["tests"]:
        lines += ["", _md_table(TEST_HEAD, _test_rows(record)), ""]
    if _answer_rows(record):
        lines += ["## Questions", "", _md_table(ANSWER_HEAD, _answer_rows(record)), ""]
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
<h2>Learning curves</h2><p>{e(LEARNING_NOTE)}</p>
{_html_table(LEARNING_HEAD, _learning_rows(record))}
<img src="{CURVES}" alt="learning curves">
{_html_table(CURVE_HEAD, _curve_rows(record))}
{_html_table(TEST_HEAD, _test_rows(record)) if record["learning"]["tests"] else ""}
{"<h2>Questions</h2>" + _html_table(ANSWER_HEAD, _answer_rows(record))
 if _answer_rows(record) else ""}
</body></html>
"""
