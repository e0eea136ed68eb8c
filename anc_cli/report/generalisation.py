"""How the robots do on partners: the win rates of every ``partners`` artefact of the folder,
as a table (robot, set of traces, wins, fresh-draw wins) and a figure (one bar a robot, one
group a set).

A set is named by its traces' folder relative to its parent (``low/held-out``); a robot by its
evolution artefact's stem (``evolved-low``) or its baseline's name.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from anc_cli.report.collect import Collection
from anc_cli.store.format import Artefact

HELD_OUT_BAR = 0.8  # the partners issue's bar: the share of held-out partners a robot wins


def set_name(traces: list[str]) -> str:
    """The folder of a set's traces (``low/held-out``), or ``mixed`` when they differ."""
    folders = {Path(t).parent for t in traces}
    if len(folders) != 1:
        return "mixed"
    folder = folders.pop()
    return f"{folder.parent.name}/{folder.name}" if folder.parent.name else folder.name


def robot_name(artefact: Artefact) -> str:
    """Who played a partners artefact's games: the evolution artefact's stem, or the
    baseline's name."""
    s = artefact.summary
    return Path(str(s.get("artefact") or "")).stem or str(s.get("controller"))


def games_set(artefact: Artefact) -> str:
    """The set a partners artefact's games were played on (:func:`set_name`)."""
    return set_name([str(t) for t in artefact["games/trace"]])


def rows(found: Collection) -> list[dict[str, Any]]:
    """One row per partners artefact, sorted by set and robot."""
    table = []
    for artefact in found.partners:
        s = artefact.summary
        row = {"set": games_set(artefact), "robot": robot_name(artefact),
               "traces": int(s["traces"]),
               "wins": int(s["wins"]), "win_rate": float(s["win_rate"])}
        if "fresh_draws" in s:
            row.update(fresh_draws=int(s["fresh_draws"]), fresh_wins=int(s["fresh_wins"]),
                       fresh_win_rate=float(s["fresh_win_rate"]))
        table.append(row)
    return sorted(table, key=lambda r: (r["set"], r["robot"]))


def markdown_table(table: list[dict[str, Any]]) -> list[str]:
    """The table's Markdown lines (none without rows)."""
    if not table:
        return []
    lines = ["## Generalisation: partners never met", "",
             "| set of traces | robot | won | win rate | won on fresh noise |",
             "|---|---|---|---|---|"]
    for r in table:
        fresh = (f"{r['fresh_wins']} of {r['fresh_draws'] * r['traces']}"
                 f" ({r['fresh_win_rate']:.0%})" if "fresh_draws" in r else "")
        lines.append(f"| {r['set']} | {r['robot']} | {r['wins']} of {r['traces']} | "
                     f"{r['win_rate']:.0%} | {fresh} |")
    return [*lines, ""]


def figure(found: Collection, out: Path, save) -> str | None:
    """Win rates by set (groups) and robot (bars), each labelled with its wins; a black tick:
    the win rate on fresh noise draws."""
    table = rows(found)
    if not table:
        return None
    sets = sorted({r["set"] for r in table})
    robots = sorted({r["robot"] for r in table})
    fig = Figure(figsize=(max(6.5, 3.0 + 0.6 * len(sets) * len(robots)), 4),
                 layout="constrained")  # room for the legend beside the bars
    ax = fig.subplots()
    width = 0.8 / len(robots)
    for j, robot in enumerate(robots):
        label: str | None = robot  # on the robot's first bar only
        for i, name in enumerate(sets):
            row = next((r for r in table if r["set"] == name and r["robot"] == robot), None)
            if row is None:
                continue
            x = i - 0.4 + (j + 0.5) * width
            ax.bar(x, row["win_rate"], width * 0.9, color=f"C{j}", label=label)
            label = None
            ax.text(x, row["win_rate"] + 0.01, f"{row['wins']}/{row['traces']}", ha="center",
                    va="bottom", fontsize=7)
            if "fresh_win_rate" in row:
                ax.plot([x - width * 0.4, x + width * 0.4], [row["fresh_win_rate"]] * 2,
                        color="black", lw=2)
    ax.axhline(HELD_OUT_BAR, color="gold", ls="--", lw=1,
               label=f"bar: {100 * HELD_OUT_BAR:.0f} % of held-out partners")
    ax.set_xticks(np.arange(len(sets)), sets)
    ax.set(ylim=(0, 1.05), ylabel="share of traces won",
           title="Win rate by set of partners (black tick: on fresh noise draws)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return save(fig, out, "generalisation.png")
