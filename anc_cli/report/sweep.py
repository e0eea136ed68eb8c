"""Statistics over a sweep folder (``anc sweep``'s): each setting's measures across its
seeds, and each of the paper's findings judged by a test across seeds, not by one seed.

A *group* is a folder of runs (``seed-<k>.h5`` beside ``seed-<k>.replay.h5`` and, with a
held-out set, ``seed-<k>.held-out.h5``), named by its path under the sweep folder. Per group
and measure: the median, the interquartile range and a bootstrap 95 % CI of the median
(``scipy.stats.bootstrap``, percentile, from the report's own indexed stream). The findings
compare the two experiments: groups side by side in one folder whose runs were evolved on the
``high`` and on the ``low`` trace. Wave activity and the state-3 share are compared by a
one-sided Mann-Whitney U test (high below low) with the Vargha-Delaney A12 effect size (the
chance that a low run's value exceeds a high run's, ties half; 0.5 is no effect), and the share
of seeds for which the one-seed finding holds (paired by seed); the low robot's wins by a
one-sided binomial test against a coin. Groups of one trace side by side (settings, or
optimisers, set against each other) are compared measure by measure (:func:`comparisons`).

Runs evolved against a set of partners (``anc sweep --trace traces/high/train``) are named by
the set (``high/train``) and paired the same way, experiment by experiment, and judged as the
pipeline's report judges its partner robots: experiment 1 by the wave on the held-out partners
(their games' mean |u - 0.5|), and each robot by the partners issue's bar, at least
:data:`~anc_cli.report.generalisation.HELD_OUT_BAR` of its held-out partners won on the run's
noise and of their games on fresh draws (``anc sweep --held-out-draws``, 2 by default), for
more seeds than a coin would give (one-sided binomial).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from anc_cli.report.collect import Trajectory
from anc_cli.report.findings import MARKEDLY_LESS
from anc_cli.report.generalisation import HELD_OUT_BAR, set_name
from anc_cli.seeding import report_stream
from anc_cli.stages.sweep import held_out_path, is_run_path, replay_path
from anc_cli.store.format import Artefact, ArtefactError, read_artefact

ALPHA = 0.05  # a finding holds across seeds when its test's p is below this
RESAMPLES = 2000  # bootstrap resamples per CI
MEASURES = {  # measure -> what it is
    "first_win_evaluation": "evaluations to the first win (runs that won)",
    "best_fitness": "best fitness, m",
    "held_out_win_rate": "share of held-out partners won",
    "held_out_fresh_win_rate": "share of held-out partners' games won on fresh noise draws",
    "fresh_win_rate": "share of fresh noise draws won",
    "wave_activity": "wave activity, mean |u - 0.5|",
    "held_out_wave_activity": "wave activity on the held-out partners, mean |u - 0.5|",
    "state3_share": "share of ticks in state 3 (the wave)",
}


@dataclass
class Group:
    """One setting's runs: each seed's measures, and the setting."""

    name: str
    trace: str  # what the runs were evolved on: a trace's stem, or a set's name (high/train)
    config: dict[str, Any]  # the runs' evolve and controller configs (their setting)
    seeds: list[int] = field(default_factory=list)
    values: dict[str, list[float | None]] = field(default_factory=dict)  # measure -> per seed
    unfinished: int = 0  # runs still under way, left out

    @property
    def experiment(self) -> str:
        """``high`` or ``low`` for the shipped traces and sets: the trace, or the set's
        experiment folder."""
        return self.trace.split("/")[0]

    @property
    def partners(self) -> bool:
        """Whether the runs were evolved against a set of partners."""
        return "/" in self.trace

    @property
    def parent(self) -> str:
        """The folder the group's folder is in (its experiment's partner is there too)."""
        return str(Path(self.name).parent)

    def measure(self, name: str) -> np.ndarray:
        """A measure's values over the seeds that have one."""
        return np.array([v for v in self.values[name] if v is not None], dtype=float)


def is_sweep(folder: Path) -> bool:
    """Whether ``folder`` holds a sweep's runs (``seed-<k>.h5``, at any depth)."""
    return any(_runs_in(folder))


def _runs_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("seed-*.h5") if is_run_path(p))


def groups(folder: Path) -> list[Group]:
    """The sweep's groups, by folder name. A run still under way (its evolution unfinished,
    or its replay not made yet) is left out and counted (``Group.unfinished``): a sweep can
    be read while it runs. ArtefactError for a folder whose runs are of different settings."""
    found: dict[Path, Group] = {}
    for path in _runs_in(folder):
        run = read_artefact(path, "evolution")
        config = {k: run.config.get(k) for k in ("evolve", "controller")}
        where = path.parent
        name = str(where.relative_to(folder)) if where != folder else folder.name
        group = found.setdefault(where, Group(name, _trained_on(run), config,
                                              values={m: [] for m in MEASURES}))
        if config != group.config or _trained_on(run) != group.trace:
            raise ArtefactError(path, f"is not of the setting of the other runs in {where}")
        if not run.meta.get("done") or not replay_path(path).exists():
            group.unfinished += 1
            continue
        group.seeds.append(run.seed)
        for measure, value in _measures(path, run).items():
            group.values[measure].append(value)
    return list(found.values())


def _trained_on(run: Artefact) -> str:
    """A run's trace's stem (``high``), or the name of its set of partners (``high/train``,
    :func:`~anc_cli.report.generalisation.set_name`)."""
    traces = run.summary.get("traces")
    if isinstance(traces, list) and len(traces) > 1:
        return set_name([str(t) for t in traces])
    return _trace_stem(run)


def _trace_stem(run: Artefact) -> str:
    """The stem of the (first) trace a run was evolved on: the one its replay plays."""
    return Path(str(run.summary.get("trace", "?"))).stem


def _measures(path: Path, run: Artefact) -> dict[str, float | None]:
    replay = Trajectory(read_artefact(replay_path(path), "trajectory"), _trace_stem(run),
                        "anc").figures  # from its ticks, as the pipeline's report reads it
    held_out = held_out_path(path)
    games = read_artefact(held_out, "partners") if held_out.exists() else None
    first_win = run.summary.get("first_win_evaluation")
    draws = replay.get("fresh_draws") or 0
    return {
        "first_win_evaluation": None if first_win is None else float(first_win),
        "best_fitness": float(run.summary["best_fitness"]),
        "held_out_win_rate": None if games is None else float(games.summary["win_rate"]),
        "held_out_fresh_win_rate": (float(games.summary["fresh_win_rate"])
                                    if games is not None and games.summary.get("fresh_draws")
                                    else None),
        "fresh_win_rate": replay["fresh_wins"] / draws if draws else None,
        "wave_activity": float(replay["wave_activity"]),
        "held_out_wave_activity": (None if games is None
                                   else float(np.mean(games["games/wave_activity"]))),
        "state3_share": float(replay.get("wave_share", 0.0)),
    }


def describe(values: np.ndarray) -> dict[str, Any]:
    """``n``, ``median``, ``iqr`` ([q25, q75]) and ``ci95`` (the median's bootstrap CI;
    None for fewer than 3 values or no spread)."""
    if values.size == 0:
        return {"n": 0, "median": None, "iqr": None, "ci95": None}
    q25, median, q75 = np.percentile(values, [25, 50, 75])
    ci = None
    if values.size >= 3 and np.ptp(values) > 0:
        result = stats.bootstrap((values,), np.median, n_resamples=RESAMPLES,
                                 method="percentile", rng=report_stream("bootstrap"))
        ci = [float(result.confidence_interval.low), float(result.confidence_interval.high)]
    return {"n": int(values.size), "median": float(median), "iqr": [float(q25), float(q75)],
            "ci95": ci}


def a12(first: np.ndarray, second: np.ndarray) -> float:
    """Vargha-Delaney A12: P(a ``first`` value > a ``second`` one) + P(equal) / 2."""
    greater = (first[:, None] > second[None, :]).mean()
    equal = (first[:, None] == second[None, :]).mean()
    return float(greater + 0.5 * equal)


@dataclass(frozen=True)
class Verdict:
    """A finding judged across seeds."""

    claim: str
    groups: tuple[str, str]  # (high, low)
    test: str
    p_value: float | None
    a12: float | None
    seeds: int  # seeds both groups have
    share_holding: float | None  # share of those seeds for which the one-seed finding holds
    holds: bool | None  # None: too few seeds to say


def verdicts(found: list[Group]) -> list[Verdict]:
    """Each finding for each pair of experiments (high and low runs of one setting)."""
    judged = []
    for high, low in _pairs(found):
        if high.partners:
            judged += [_less("High-activity partners never met: markedly less wave on the "
                             "held-out partners, mean |u - 0.5|",
                             "held_out_wave_activity", high, low),
                       _held_out_bar(high, high, low), _held_out_bar(low, high, low)]
            continue
        judged += [_less("High-activity human: markedly less wave, mean |u - 0.5|",
                         "wave_activity", high, low),
                   _less("High-activity human: markedly fewer ticks in state 3, the wave",
                         "state3_share", high, low),
                   _wins(low, high)]
    return judged


def _pairs(found: list[Group]) -> list[tuple[Group, Group]]:
    """The experiments to compare: a high and a low group side by side in one folder (the
    two experiments of one climber: their budgets and comparisons may differ by design, as
    ``make all``'s do)."""
    return [(high, low) for high in found if high.experiment == "high"
            for low in found if low.experiment == "low" and low.parent == high.parent
            and low.partners == high.partners]


def _paired(high: Group, low: Group, measure: str) -> list[tuple[float, float]]:
    ours = dict(zip(low.seeds, low.values[measure], strict=True))
    return [(h, ours[s]) for s, h in zip(high.seeds, high.values[measure], strict=True)
            if s in ours and h is not None and ours[s] is not None]


def _less(claim: str, measure: str, high: Group, low: Group) -> Verdict:
    hi, lo = high.measure(measure), low.measure(measure)
    pairs = _paired(high, low, measure)
    share = (float(np.mean([lo_ > 0 and h / lo_ <= MARKEDLY_LESS for h, lo_ in pairs]))
             if pairs else None)  # the one-seed finding's own rule (report.findings)
    if hi.size < 2 or lo.size < 2:
        return Verdict(claim, (high.name, low.name), "Mann-Whitney U (high < low)", None,
                       None, len(pairs), share, None)
    p = float(stats.mannwhitneyu(hi, lo, alternative="less").pvalue)
    return Verdict(claim, (high.name, low.name), "Mann-Whitney U (high < low)", p,
                   a12(lo, hi), len(pairs), share, p < ALPHA)


def _wins(low: Group, high: Group) -> Verdict:
    claim = "Low-activity human: the robot lifts the ball out (its best run wins)"
    won = np.array([v is not None for v in low.values["first_win_evaluation"]])
    return _more_than_a_coin(claim, (high.name, low.name), "binomial (wins > 1/2)", won)


def _more_than_a_coin(claim: str, names: tuple[str, str], test: str,
                      held: np.ndarray) -> Verdict:
    """A finding that holds for some seeds (``held``, a bool per seed), judged against a coin
    by a one-sided binomial test."""
    if held.size == 0:
        return Verdict(claim, names, test, None, None, 0, None, None)
    p = float(stats.binomtest(int(held.sum()), int(held.size), 0.5,
                              alternative="greater").pvalue)
    return Verdict(claim, names, test, p, None, int(held.size), float(held.mean()), p < ALPHA)


def _held_out_bar(group: Group, high: Group, low: Group) -> Verdict:
    """The partners issue's bar across seeds for ``group`` (``high`` or ``low``): the share
    of seeds whose robot wins at least :data:`HELD_OUT_BAR` of its held-out partners on the
    run's noise and, where they were played (``anc sweep --held-out-draws``), of their games
    on fresh noise draws."""
    rates = group.values["held_out_win_rate"]
    fresh = group.values["held_out_fresh_win_rate"]
    also = " on the run's noise and on fresh draws" if any(f is not None for f in fresh) else ""
    claim = (f"{group.experiment.capitalize()}-activity partners never met: the robot wins "
             f"at least {100 * HELD_OUT_BAR:.0f} % of them{also}")
    met = np.array([rate >= HELD_OUT_BAR and (drawn is None or drawn >= HELD_OUT_BAR)
                    for rate, drawn in zip(rates, fresh, strict=True) if rate is not None],
                   dtype=bool)
    return _more_than_a_coin(claim, (high.name, low.name), "binomial (seeds > 1/2)", met)


COMPARED = ("first_win_evaluation", "best_fitness", "held_out_win_rate",
            "held_out_fresh_win_rate")


def comparisons(found: list[Group]) -> list[dict[str, Any]]:
    """Settings set against each other: each pair of groups of one trace side by side in one
    folder (``hill``, ``hill-children-4`` and ``cma`` of ``make compare``), on each measure of
    :data:`COMPARED` both have: a two-sided Mann-Whitney U test and A12 (the chance that the
    first group's value exceeds the second's)."""
    rows = []
    for k, first in enumerate(found):
        for second in found[k + 1:]:
            if first.trace != second.trace or first.parent != second.parent:
                continue
            for measure in COMPARED:
                a, b = first.measure(measure), second.measure(measure)
                if a.size < 2 or b.size < 2:
                    continue
                p = float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
                rows.append({"groups": [first.name, second.name], "measure": measure,
                             "medians": [float(np.median(a)), float(np.median(b))],
                             "p_value": p, "a12": a12(a, b), "differ": p < ALPHA})
    return rows


def statistics(found: list[Group]) -> dict[str, Any]:
    """Every group's measures described, the verdicts and the comparisons: the report's
    ``--json``."""
    return {"groups": {g.name: {"trace": g.trace, "seeds": g.seeds, "unfinished": g.unfinished,
                                "strategy": (g.config.get("evolve") or {}).get("strategy",
                                                                               "hill"),
                                **{m: describe(g.measure(m)) for m in MEASURES}}
                       for g in found},
            "verdicts": [vars(v) | {"groups": list(v.groups)} for v in verdicts(found)],
            "comparisons": comparisons(found)}
