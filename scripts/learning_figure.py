"""The docs' learning-curve figure from ``bench/learn.py --json`` runs.

    python scripts/learning_figure.py RUN.json [RUN.json ...] --out docs/images/learning.png

One panel a run (learn on, learn off, busy players...): each player's ball top height against
the game number (a filled dot: won), and beneath it the robot's wave amount (mean |u - 0.5|)
where the run recorded it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from anc_cli.config import WorldConfig  # noqa: E402
from anc_cli.sim.game import exit_height  # noqa: E402


def panel(axis, wave_axis, run: dict, title: str) -> None:
    for k, player in enumerate(run["players"]):
        games = list(range(1, len(player["outcomes"]) + 1))
        colour = f"C{k % 10}"
        heights = player["top_height_m"] or [None] * len(games)
        if any(h is not None for h in heights):
            axis.plot(games, heights, "-", color=colour, alpha=0.6)
            for game, height, outcome in zip(games, heights, player["outcomes"], strict=True):
                axis.plot(game, height, "o", color=colour,
                          fillstyle="full" if outcome == "won" else "none")
        if player["wave_activity"]:
            wave_axis.plot(games, player["wave_activity"], "o-", color=colour, alpha=0.7)
    axis.axhline(exit_height(WorldConfig()), color="#1a7f37", linestyle="--", linewidth=1)
    axis.text(1, exit_height(WorldConfig()), " exit", color="#1a7f37", va="bottom")
    won = sum(o == "won" for p in run["players"] for o in p["outcomes"])
    total = sum(len(p["outcomes"]) for p in run["players"])
    axis.set(title=f"{title}: {won} of {total} games won", ylabel="ball's top height (m)")
    wave_axis.set(xlabel="game", ylabel="robot's wave amount")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--titles", nargs="*", default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    runs = [json.loads(path.read_text()) for path in args.runs]
    titles = args.titles or [f"{r['habits']} players, learn {'on' if r['learn'] else 'off'}"
                             for r in runs]
    fig, axes = plt.subplots(2, len(runs), figsize=(4.2 * len(runs), 5.2), sharex=True,
                             squeeze=False, gridspec_kw={"height_ratios": [2, 1]})
    for k, (run, title) in enumerate(zip(runs, titles, strict=True)):
        panel(axes[0][k], axes[1][k], run, title)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
