"""Why a ``--compare mean`` run leaves a still robot for a waving one: for each accepted
mutant that waves (mean |u - 0.5| at least 0.05 on its draw) whose parent stood still, the bar
it met, rebuilt by replaying the still parent on the draws of the generations it was parent
for (tell's arithmetic, in its order), and whether a dropped ball (a negative score) was among
those replays. A check first replays the parent on its own draw: it must score its history's
score to the bit.

    python scripts/still_switches.py artefacts/evolved-high.h5

Prints a line a switch and a summary (docs/sweeps.md, "Why the busy human's robot does not
stand still for every seed"). A run of one climb, one mutant a generation.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

from anc_cli.evolve.climber import replayed_score
from anc_cli.evolve.fitness import evaluate
from anc_cli.stages.replay import evolved_robot
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import ArtefactError

STILL = 0.05  # mean |u - 0.5| under this on its own draw: a robot that stands still


def switch(out: Path, state, k: int, cfg) -> tuple[list[float], float]:
    """The still parent's (entry ``k - 1``) replay scores before entry ``k`` was kept, and the
    bar they made."""
    parent = evolved_robot(out, accepted=k - 1)
    own = evaluate(parent.problem, parent.genes, parent.noise).score(cfg)
    if own != state.history_score[k - 1]:
        raise ArtefactError(out, f"entry {k - 1} replays to {own}, not its "
                                 f"{state.history_score[k - 1]}: other nets or code")
    first, last = state.history_evaluation[k - 1] + 1, state.history_evaluation[k]
    replays = [evaluate(parent.problem, parent.genes, g) for g in range(first, last + 1)]
    bar, _ = replayed_score(state.history_score[k - 1], 1, replays, cfg)
    return [r.score(cfg) for r in replays], bar


def main(out: Path) -> None:
    record = read_evolution(out)
    state, cfg = record.state, record.evolve
    if cfg.children != 1 or cfg.compare != "mean" or record.state.history_climb:
        raise ArtefactError(out, "is not a --compare mean run of one climb, one mutant a "
                                 "generation")
    wave, scores = state.history_wave_activity, state.history_score
    bars, after_drop = [], 0
    for k in range(1, len(wave)):
        if not wave[k - 1] < STILL <= wave[k]:
            continue
        replays, bar = switch(out, state, k, cfg)
        dropped = min(replays) < 0
        after_drop += dropped
        bars.append(bar)
        print(f"entry {k} at mutant {state.history_evaluation[k]}: the still parent's "
              f"{len(replays)} replays, worst {min(replays):.3f}, bar {bar:.4f}; the waving "
              f"mutant {scores[k]:.4f} (wave {wave[k]:.3f})", flush=True)
    if bars:
        print(f"{out}: {len(bars)} switches from still to waving, {after_drop} after a dropped "
              f"ball among the still parent's replays; median bar {statistics.median(bars):.4f}")
    else:
        print(f"{out}: no switch from still to waving")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: python scripts/still_switches.py RUN.h5", file=sys.stderr)
        sys.exit(2)
    try:
        main(Path(sys.argv[1]))
    except ArtefactError as error:  # a wrong or missing run: one line, no traceback
        print(error, file=sys.stderr)
        sys.exit(2)
