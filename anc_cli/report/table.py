"""How the report's tables show values (shared by the documents and the terminal table)."""

from __future__ import annotations

from typing import Any

COLUMNS = {"experiment": "experiment", "effort_cost": "price, m per bend-s",
           "genes": "genes", "ball_weight": "5-flop ball weight",
           "evaluations": "evaluations", "accepted": "accepted",
           "best_fitness": "best fitness, m", "first_win_evaluation": "first win at",
           "outcome": "evolved robot", "fresh_wins": "wins, fresh noise", "rise_m": "rise, m",
           "wave_activity": "wave |u-0.5|",
           "wave_share": "state-3 share", "intrinsic_share": "intrinsic share",
           "straight_outcome": "straight", "wave_outcome": "fixed wave"}


def cell(value: Any) -> str:
    """A table cell: floats to 3 places, None as a dash."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def md(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def verdict(holds: bool | None) -> str:
    return {True: "reproduced", False: "not reproduced", None: "not measured"}[holds]
