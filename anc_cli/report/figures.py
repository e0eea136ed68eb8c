"""The report's figures, one PNG each, drawn with matplotlib's object API (no pyplot, no display).

Each function takes the collected artefacts, writes its PNG atomically into ``out`` and returns
the file name, or None when the folder lacks what the figure needs.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from anc_cli.atomic import atomic_path
from anc_cli.brain.controller import INTRINSIC, STIMULUS
from anc_cli.report import generalisation
from anc_cli.report.collect import (
    EXPERIMENTS,
    Collection,
    Trajectory,
    activity_totals,
    flop5_occupancy,
)

DPI = 110
CONTROLLER_STYLE = {"anc": ("evolved robot", "tab:red", "-"),
                    "straight": ("baseline: straight", "tab:gray", "--"),
                    "wave": ("baseline: fixed wave", "tab:blue", ":")}
MODULE_COLOURS = {"flop5": "tab:purple", "flop3": "tab:pink", "timing": "tab:olive",
                  "presence": "tab:cyan", "position": "tab:blue"}


def _save(fig: Figure, out: Path, name: str) -> str:
    with atomic_path(out / name) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)
    return name


def _panels(count: int, width: float, height: float, extra: float = 0.0,
            sharey: bool = False) -> tuple[Figure, np.ndarray]:
    """A figure of ``count`` panels side by side, each ``width`` x ``height`` inches."""
    fig = Figure(figsize=(width * count + extra, height), layout="constrained")
    return fig, np.atleast_1d(fig.subplots(1, count, sharey=sharey))


def _title(trace: str) -> str:
    return EXPERIMENTS.get(trace, f"trace {trace}")


def fitness_history(found: Collection, out: Path) -> str | None:
    """Fitness of every accepted chromosome against its index and its evaluation count, and
    (runs that kept it) how much it bent, against the evaluation count."""
    runs = {t: found.evolutions[t] for t in found.experiments if t in found.evolutions}
    if not runs:
        return None
    fig = Figure(figsize=(14, 4), layout="constrained")
    by_accepted, by_evaluation, bending = fig.subplots(1, 3)
    for trace, run in runs.items():
        fitness, evaluation = run["history/fitness"], run["history/evaluation"]
        label = f"{_title(trace)} ({len(fitness) - 1} accepted)"
        by_accepted.step(np.arange(len(fitness)), fitness, where="post", label=label)
        by_evaluation.step(evaluation, fitness, where="post", label=label)
        wave = run["history/wave_activity"] if "history/wave_activity" in run else None
        if wave is not None and np.all(np.isfinite(wave)):
            bending.step(evaluation, wave, where="post", label=_title(trace))
    by_accepted.set(xlabel="accepted mutations", ylabel="fitness: ball rise, m (clipped at 0)",
                    title="Fitness of each accepted mutant")
    by_evaluation.set(xlabel="evaluations (mutants tried)", ylabel="fitness, m",
                      title="... against the mutants tried")
    bending.set(xlabel="evaluations (mutants tried)", ylabel="wave activity, mean |u - 0.5|",
                title="How much each accepted mutant bent", ylim=(0.0, 0.5))
    for ax in (by_accepted, by_evaluation, bending):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    return _save(fig, out, "fitness.png")


def height_replays(found: Collection, trace: str) -> list[Trajectory]:
    """The replays of ``trace`` whose ball is in play (a ``--no-ball`` replay parks it on the
    floor, out of reach: it is not a game), the evolved robot first, then the baselines."""
    order = list(CONTROLLER_STYLE)
    return sorted((r for r in found.replays.get(trace, ()) if r.with_ball),
                  key=lambda r: order.index(r.controller) if r.controller in order else 9)


def ball_height(found: Collection, out: Path) -> str | None:
    """Ball height over time for the evolved robot and the baselines, one panel per trace."""
    traces = [t for t in found.experiments if height_replays(found, t)]
    if not traces:
        return None
    fig, axes = _panels(len(traces), width=5, height=4, sharey=True)
    for ax, trace in zip(axes, traces, strict=True):
        replays = height_replays(found, trace)
        for replay in replays:
            name, colour, style = CONTROLLER_STYLE.get(replay.controller,
                                                       (replay.controller, "k", "-"))
            outcome = replay.artefact.summary.get("outcome") or "time up"
            ax.plot(replay.arrays["time"], replay.arrays["ball/position"][:, 1], style,
                    color=colour, label=f"{name} ({outcome})")
        cfg = replays[0].world
        ax.axhline(cfg.n_joints * cfg.segment_length + cfg.ball_radius, color="green", lw=0.8,
                   label="won above this (robot top + radius)")
        ax.axhline(cfg.ball_radius, color="black", lw=0.8, label="lost below (on the floor)")
        ax.set(xlabel="time, s", title=_title(trace))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("ball centre height, m")
    return _save(fig, out, "ball_height.png")


def kymograph(found: Collection, out: Path) -> str | None:
    """Muscle commands u - 0.5 over time (x) and joint (y) for each evolved robot."""
    replays = found.evolved_replays()
    if not replays:
        return None
    fig, axes = _panels(len(replays), width=5, height=3.8, extra=1)
    image = None
    for ax, replay in zip(axes, replays, strict=True):
        u, time = replay.arrays["robot/outputs"], replay.arrays["time"]
        image = ax.imshow((u - 0.5).T, aspect="auto", origin="lower", cmap="RdBu_r",
                          vmin=-0.5, vmax=0.5, interpolation="nearest",
                          extent=(time[0], time[-1], -0.5, u.shape[1] - 0.5))
        ax.axvline(replay.release_tick * replay.world.control_dt, color="k", lw=0.8, ls="--")
        figures = replay.figures
        ax.set(xlabel="time, s (dashed: ball released)", ylabel="joint (0 = floor)",
               title=f"{_title(replay.trace)}\nwave activity {figures['wave_activity']:.3f}")
    fig.colorbar(image, ax=list(axes), label="muscle command u - 0.5 (0 = straight)")
    fig.suptitle("Muscle commands (kymograph)")
    return _save(fig, out, "kymograph.png")


def flop5_states(found: Collection, out: Path) -> str | None:
    """Share of ticks in each 5-flop state, ball touching vs not, per evolved robot."""
    replays = found.evolved_replays()
    if not replays:
        return None
    fig, axes = _panels(len(replays), width=5, height=3.8, sharey=True)
    states = np.arange(1, 6)
    for ax, replay in zip(axes, replays, strict=True):
        occupancy = flop5_occupancy(replay, found.evolved_replay(replay.trace, with_ball=False))
        for offset, (side, (shares, count)) in zip((-0.2, 0.2), occupancy.items(), strict=True):
            ax.bar(states + offset, shares, width=0.4, label=f"{side} ({count} ticks)")
        ax.set_xticks(states, ["1 default", "2 hold", "3 wave", "4 hold", "5 hold"])
        ax.set(xlabel="5-flop state", title=_title(replay.trace), ylim=(0, 1))
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("share of ticks")
    fig.suptitle("5-flop state with the ball touching, and replayed with no ball in reach")
    return _save(fig, out, "flop5_states.png")


def intrinsic_share(found: Collection, out: Path) -> str | None:
    """Each module's share of the controller's activity (stacked), intrinsic ones below."""
    replays = found.evolved_replays()
    if not replays:
        return None
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    order = [*INTRINSIC, *STIMULUS]
    for i, replay in enumerate(replays):
        totals = activity_totals(replay)
        whole = sum(totals[m] for m in order) or 1.0
        bottom = 0.0
        for module in order:
            share = totals[module] / whole
            ax.bar(i, share, bottom=bottom, color=MODULE_COLOURS[module],
                   label=module if i == 0 else None, hatch="" if module in INTRINSIC else "//")
            bottom += share
        intrinsic = sum(totals[m] for m in INTRINSIC) / whole
        ax.text(i, intrinsic, f"intrinsic {intrinsic:.0%}", ha="center", va="bottom", fontsize=8,
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    ax.axhspan(0.6, 0.8, color="gold", alpha=0.2, label="paper: 60-80 % intrinsic")
    ax.set_xticks(range(len(replays)), [_title(r.trace).split(":")[0] for r in replays])
    ax.set(ylabel="share of summed neuron outputs", ylim=(0, 1),
           title="Intrinsic (n-flops, timing; plain) vs stimulus-driven (hatched)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return _save(fig, out, "intrinsic_share.png")


def pretraining(found: Collection, out: Path) -> str | None:
    """Each net's training curve and how far its bar is met."""
    nets = found.nets
    if not nets:
        return None
    fig = Figure(figsize=(11, 4), layout="constrained")
    curves, bars = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.3]})
    for name, artefact in sorted(nets.items()):
        loss = np.maximum(artefact["train/loss"], 1e-12)
        curves.semilogy(np.arange(len(loss)), loss, label=name)
    curves.set(xlabel="L-BFGS iteration", ylabel="training loss above its floor (log)",
               title="Pretraining curves")
    curves.grid(alpha=0.3)
    curves.legend(fontsize=8)
    labels, margins, colours, values = [], [], [], []
    for name, artefact in sorted(nets.items()):
        for bar_name, bar in artefact.summary.get("bars", {}).items():
            labels.append(f"{name}: {bar_name}")
            margins.append(_margin(bar))
            colours.append("tab:green" if bar["met"] else "tab:red")
            values.append(f"{bar['value']:.6g} {'>=' if bar['at_least'] else '<='} "
                          f"{bar['threshold']:.6g}")
    bars.barh(range(len(labels)), margins, color=colours)
    for row, (margin, text) in enumerate(zip(margins, values, strict=True)):
        bars.text(min(margin, 1.15) - 0.02, row, text, ha="right", va="center", fontsize=7,
                  color="white")
    bars.axvline(1.0, color="k", lw=1)
    bars.set_yticks(range(len(labels)), labels, fontsize=7)
    bars.invert_yaxis()
    bars.set(xlabel="margin: measured / bar (bar / measured for an upper bound)",
             xlim=(0, 1.2), title="Held-out bars (green: met, at or right of the line)")
    return _save(fig, out, "pretraining.png")


def _margin(bar: dict) -> float:
    """How far a bar is met: 1 at the bar, above 1 beyond it."""
    if not bar["threshold"]:
        return 1.0
    if bar["at_least"]:
        return bar["value"] / bar["threshold"]
    return bar["threshold"] / max(bar["value"], 1e-12)


FIGURES: dict[str, tuple[str, Callable[[Collection, Path], str | None]]] = {
    "fitness": ("Fitness against accepted mutations and mutants tried", fitness_history),
    "ball_height": ("Ball height over time: evolved robots and baselines", ball_height),
    "kymograph": ("Muscle commands of the evolved robots (time x joint)", kymograph),
    "flop5_states": ("5-flop state occupancy with and without the ball", flop5_states),
    "intrinsic_share": ("Intrinsic share of the controller's activity", intrinsic_share),
    "pretraining": ("Pretraining curves and bars", pretraining),
    "generalisation": ("Win rates on partners never met",
                       lambda found, out: generalisation.figure(found, out, _save)),
}


def draw_all(found: Collection, out: Path) -> dict[str, str]:
    """Every figure the folder allows: key -> PNG file name (relative to ``out``)."""
    out.mkdir(parents=True, exist_ok=True)
    drawn = {}
    for key, (_, draw) in FIGURES.items():
        name = draw(found, out)
        if name is not None:
            drawn[key] = name
    return drawn

