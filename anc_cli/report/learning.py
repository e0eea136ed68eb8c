"""A study's learning curves (``anc serve --study`` with ``learn`` conditions): per
participant and condition, each game's outcome, the ball's top height and the robot's wave
amount against the game's number, the robot version it was played beside, the wait before
it and the mutants the learning job after it evaluated; by condition, the curves' means,
games to competence, the waits (p50, p95) and the test between conditions.

Games to competence: the games played before the first run of five of which four are won
(0: from the first game; None: no such run). The test between two conditions is the sweeps'
(:mod:`anc_cli.report.sweep`): a two-sided Mann-Whitney U on each participant's share of
games won in the second half of the condition's games, with Vargha-Delaney's A12.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from anc_cli.report.sweep import a12
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import ArtefactError, read_artefact

COMPETENCE = (4, 5)  # four games won of five in a row
LINEAGES = "learning"  # anc serve's lineages, in the study's folder


def learning_curves(folder: Path, record: dict[str, Any]) -> dict[str, Any]:
    """The curves of the study in ``folder`` whose record (:func:`anc_cli.store.study.status`)
    is ``record``: ``by_participant`` (one entry per participant and condition) and
    ``by_condition``, and ``tests`` between conditions."""
    curves = [_curve(folder, participant["id"], condition, games)
              for participant in record["by_participant"]
              for condition, games in _by_condition(participant["games"])]
    conditions = sorted({curve["condition"] for curve in curves})
    by_condition = {name: _summary([c for c in curves if c["condition"] == name])
                    for name in conditions}
    return {"by_participant": curves, "by_condition": by_condition,
            "tests": _tests(curves, conditions)}


def _by_condition(games: list[dict]) -> list[tuple[str, list[dict]]]:
    ordered = sorted(games, key=lambda g: (g["condition"], g["game"]))
    return [(name, list(group)) for name, group in
            itertools.groupby(ordered, key=lambda g: g["condition"])]


def _curve(folder: Path, participant: str, condition: str, games: list[dict]) -> dict:
    lineage = _lineage(folder / LINEAGES / f"{participant}-{condition}")
    by_file = {Path(g["path"]).name: g for g in (lineage or {}).get("games", [])}
    points = []
    for game in games:
        played = _played(folder / game["file"])
        kept = by_file.get(game["file"], {})
        number = kept.get("number")
        points.append({
            "game": game["game"], "won": game["outcome"] == "won",
            "outcome": game["outcome"], "finished": game["finished"],
            "top_height_m": played.get("top_height_m", kept.get("top_height_m")),
            "wave_activity": played.get("wave_activity", kept.get("wave_activity")),
            "wait_s": played.get("wait_s", kept.get("wait_s")), "robot": kept.get("robot"),
            "evaluations": None if number is None else _job_evaluations(folder, participant,
                                                                        condition, number)})
    won = [p["won"] for p in points]
    return {"participant": participant, "condition": condition, "learns": lineage is not None,
            "games": points, "games_to_competence": games_to_competence(won)}


def games_to_competence(won: list[bool]) -> int | None:
    """The games played before the first five in a row of which four are won (None: none)."""
    wins, run = COMPETENCE
    for start in range(0, len(won) - run + 1):
        if sum(won[start:start + run]) >= wins:
            return start
    return None


def _lineage(folder: Path) -> dict | None:
    index = folder / "lineage.json"
    if not index.is_file():
        return None
    try:
        return json.loads(index.read_text())
    except (OSError, ValueError) as err:
        raise ArtefactError(index, f"cannot be read as a lineage ({err})") from None


def _played(game: Path) -> dict[str, Any]:
    """What the game's file recorded of its play (nothing when it is gone)."""
    if not game.is_file():
        return {}
    return dict(read_artefact(game, "trace").meta.get("played", {}))


def _job_evaluations(folder: Path, participant: str, condition: str, game: int) -> int | None:
    """The mutants the learning job after game ``game`` evaluated (None: it made none)."""
    job = folder / LINEAGES / f"{participant}-{condition}" / f"job-{game}.h5"
    return read_evolution(job).state.evaluations if job.is_file() else None


def _summary(curves: list[dict]) -> dict[str, Any]:
    longest = max((len(c["games"]) for c in curves), default=0)

    def mean_by_game(key: str) -> list[float | None]:
        means = []
        for k in range(longest):
            values = [float(c["games"][k][key]) for c in curves
                      if k < len(c["games"]) and c["games"][k][key] is not None]
            means.append(round(float(np.mean(values)), 4) if values else None)
        return means

    waits = [p["wait_s"] for c in curves for p in c["games"] if p["wait_s"] is not None]
    spent = [p["evaluations"] for c in curves for p in c["games"] if p["evaluations"]]
    reached = [c["games_to_competence"] for c in curves if c["games_to_competence"] is not None]
    return {"participants": len(curves), "learns": any(c["learns"] for c in curves),
            "won_by_game": mean_by_game("won"), "top_height_by_game": mean_by_game("top_height_m"),
            "wave_by_game": mean_by_game("wave_activity"),
            "competent": len(reached),
            "games_to_competence_median": float(np.median(reached)) if reached else None,
            "wait_s": None if not waits else {"p50": round(float(np.percentile(waits, 50)), 3),
                                              "p95": round(float(np.percentile(waits, 95)), 3)},
            "evaluations_per_game": round(float(np.mean(spent)), 1) if spent else None}


def late_win_share(curve: dict) -> float:
    """A participant's share of games won in the second half of a condition's games."""
    won = [p["won"] for p in curve["games"]]
    late = won[len(won) // 2:]
    return float(np.mean(late)) if late else 0.0


def _tests(curves: list[dict], conditions: list[str]) -> list[dict[str, Any]]:
    tests = []
    for first, second in itertools.combinations(conditions, 2):
        a = np.array([late_win_share(c) for c in curves if c["condition"] == first])
        b = np.array([late_win_share(c) for c in curves if c["condition"] == second])
        if len(a) < 2 or len(b) < 2:
            continue
        same = np.all(a == a[0]) and np.array_equal(a, b)
        p = 1.0 if same else float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
        tests.append({"conditions": [first, second], "measure": "late win share",
                      "test": "Mann-Whitney U, two-sided", "p_value": p, "a12": a12(a, b),
                      "n": [int(a.size), int(b.size)]})
    return tests
