"""anc from Python: a small facade over the stages, the functions the ``anc`` commands call.

Nothing here is a second implementation: each function builds the request a command would and
calls the stage, so a result from Python is the command's, bit for bit.

```python
from anc_cli import api
trace = api.bot_trace("low", seed=1, seconds=20)              # a passive human (a bot)
api.replay("straight", "traces/low.h5").outcome               # a baseline on a trace
run = api.evolve("traces/low.h5", "runs/low.h5", preset="low", evaluations=50)
api.load("runs/low.h5").state.parent_fitness                  # any artefact, typed
api.replay("runs/low.h5", "traces/low/held-out")["win_rate"]  # a robot on a set
[f.claim for f in api.findings("artefacts")]                  # the paper's findings
```

May import: the leaves, `anc_cli.sim`, `anc_cli.brain`, `anc_cli.evolve`, `anc_cli.store`,
`anc_cli.stages` and `anc_cli.report`.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from anc_cli.config import ControllerConfig, WorldConfig
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.presets import PRESETS, with_preset
from anc_cli.evolve.stop import StopRule
from anc_cli.sim.baselines import BASELINES
from anc_cli.sim.bots import record_bot
from anc_cli.sim.game import EpisodeResult
from anc_cli.sim.trace import Trace
from anc_cli.stages.evolve import EvolveRequest, evolve_experiment
from anc_cli.stages.partners import play_set, trace_set
from anc_cli.stages.replay import replay_baseline, replay_evolved
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import Artefact, read_artefact, read_header
from anc_cli.store.partners import read_partners
from anc_cli.store.trace import read_trace, write_trace
from anc_cli.store.weights import read_weights

__all__ = ["PRESETS", "bot_trace", "evolve", "findings", "load", "replay"]

Pathish = os.PathLike | str
STOP_FIELDS = ("accepted", "evaluations", "minutes", "target", "until_unbeatable")
CONTROLLER_FIELDS = tuple(f.name for f in dataclasses.fields(ControllerConfig))
EVOLVE_FIELDS = tuple(f.name for f in dataclasses.fields(EvolveConfig))


def load(path: Pathish) -> Any:
    """Any artefact as its typed object: a ``trace`` as `anc_cli.sim.trace.Trace`, an
    ``evolution`` as `anc_cli.store.evolution.EvolutionRecord`, a ``weights`` artefact
    as its `anc_cli.brain.mlp.MLP`, a ``partners`` one as its summary (a dict), and a
    ``trajectory`` as the `anc_cli.store.format.Artefact` (every tick's datasets).
    `anc_cli.store.format.ArtefactError` for a bad file."""
    kind = read_header(path)["anc_kind"]
    if kind == "trace":
        return read_trace(path)
    if kind == "evolution":
        return read_evolution(path)
    if kind == "weights":
        return read_weights(path, read_artefact(path).config["net"])[0]
    if kind == "partners":
        return read_partners(path)
    return read_artefact(path)


def replay(robot: Pathish, trace: Pathish | None = None, *, draws: int = 0,
           accepted: int | None = None) -> EpisodeResult | dict[str, Any]:
    """Play ``robot`` (an evolution artefact, or a baseline's name: straight, wave) on
    ``trace``, as ``anc replay`` does: one trace file gives the game's
    `anc_cli.sim.game.EpisodeResult` (an evolved robot's own trace by default); a
    folder of traces gives the set's summary (each game, the wins, the win rate; ``draws``
    fresh noise draws a trace). ``accepted``: the run's k-th accepted chromosome."""
    baseline = str(robot) if str(robot) in BASELINES else None
    where = None if trace is None else Path(trace)
    if where is not None and where.is_dir():
        traces = trace_set([where])
        return play_set(traces, None if baseline else Path(robot), baseline, draws=draws,
                        accepted=accepted)
    if baseline is not None:
        if where is None:
            raise ValueError("a baseline needs a trace to play")
        return replay_baseline(where, baseline).result
    return replay_evolved(Path(robot), where, accepted=accepted, draws=draws).result


def evolve(traces: Pathish | list[Pathish], out: Pathish, *,
           weights_dir: Pathish = "artefacts", preset: str | None = None, seed: int = 0,
           workers: int = 1, resume: bool = False, **options: Any) -> dict[str, Any]:
    """Evolve a robot as ``anc evolve`` does; the run's summary. ``traces``: a trace, a folder
    of them, or a list; ``preset``: one of `PRESETS` (its options, then ``options``
    over them); ``options``: ``anc evolve``'s options by their Python names (``evaluations=
    800``, ``effort_cost=0.02``, ``initiator_gene=True``, ``touch_patience=25``, ...)."""
    known = {*STOP_FIELDS, *CONTROLLER_FIELDS, *EVOLVE_FIELDS}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"evolve() got options anc evolve does not take: {', '.join(unknown)}")
    chosen = with_preset(options, set(options), preset)
    stop = StopRule(**{k: chosen[k] for k in STOP_FIELDS if k in chosen})
    if not stop.is_set():
        raise ValueError("give a budget: accepted, evaluations, minutes or target")
    given = [traces] if isinstance(traces, str | os.PathLike) else list(traces)
    request = EvolveRequest(
        traces=trace_set([Path(t) for t in given]), weights_dir=Path(weights_dir),
        out=Path(out), seed=seed, workers=workers, resume=resume, stop=stop, preset=preset,
        evolve=EvolveConfig(**{k: chosen[k] for k in EVOLVE_FIELDS if k in chosen}),
        controller=ControllerConfig(**{k: chosen[k] for k in CONTROLLER_FIELDS
                                       if k in chosen}))
    return evolve_experiment(request)


def bot_trace(kind: str = "low", *, habits: str = "narrow", seed: int = 1,
              seconds: float = 20.0, out: Pathish | None = None,
              world: WorldConfig | None = None) -> Trace:
    """A scripted human's keys, as ``anc record --bot`` makes them: ``low`` (passive) or
    ``high`` (busy), with ``habits`` narrow, wide or busy; written as a trace artefact to
    ``out`` when given."""
    trace, _ = record_bot(kind, world or WorldConfig(), seed, seconds, spread=habits)
    if out is not None:
        write_trace(out, trace, seed)
    return trace


def findings(folder: Pathish = "artefacts") -> list:
    """The paper's findings measured on a folder of artefacts, as ``anc report`` sets them
    out: each a claim, what was measured, and whether it holds
    (`anc_cli.report.findings.Finding`)."""
    from anc_cli.report.collect import collect
    from anc_cli.report.findings import findings as measured

    return measured(collect(folder))


def artefact(path: Pathish) -> Artefact:
    """Any artefact as it is stored: root attributes, every dataset (an ``anc info``)."""
    return read_artefact(path)
