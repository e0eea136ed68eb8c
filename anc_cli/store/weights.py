"""The ``weights`` artefact: one pretrained net (SPEC §4), and the brain read from four of them.

Datasets ``net/W0``, ``net/b0``, ... (``W`` (inputs, outputs)) and the curve ``train/loss``
(the loss above its floor per iteration). ``config`` holds the net's name, its recipe and the
world it was trained for; ``summary`` every bar with its measured value, the other figures, and
the seconds it took.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from anc_cli.brain.controller import NETS, Brain
from anc_cli.brain.mlp import MLP
from anc_cli.brain.training import Pretrained
from anc_cli.config import WorldConfig, from_dict
from anc_cli.store.format import (
    Artefact,
    ArtefactError,
    InputRef,
    KindSpec,
    input_ref,
    read_artefact,
    register_kind,
    write_artefact,
)

WEIGHTS = register_kind(
    KindSpec(kind="weights", schema=1, required=("train/loss",), finite=("net",))
)


def summary_of(result: Pretrained) -> dict[str, Any]:
    """The headline figures written into the artefact (and printed by ``anc pretrain``)."""
    return {
        "net": result.name,
        "bars_met": result.met,
        "bars": {bar.name: bar.to_dict() for bar in result.bars},
        "figures": result.figures,
        "final_loss": float(result.loss[-1]),
        "iterations": int(len(result.loss) - 1),
        "seconds": round(result.seconds, 3),
    }


def write_weights(path: os.PathLike | str, result: Pretrained, cfg: WorldConfig,
                  seed: int) -> Path:
    """Write a pretrained net as a ``weights`` artefact (atomically)."""
    datasets = {f"net/{k}": v for k, v in result.net.to_arrays().items()}
    datasets["train/loss"] = result.loss
    config = {"net": result.name, "recipe": result.recipe, "world": cfg.to_dict()}
    meta = {"net": result.name, "sizes": result.net.sizes}
    return write_artefact(path, WEIGHTS.kind, datasets, config=config, seed=seed,
                          meta=meta, summary=summary_of(result))


def read_weights(path: os.PathLike | str, name: str,
                 cfg: WorldConfig | None = None) -> tuple[MLP, Artefact]:
    """Read net ``name`` from a weights artefact; ArtefactError if it is another net, has
    inconsistent layers, or (with ``cfg``) was trained for another world."""
    artefact = read_artefact(path, WEIGHTS.kind)
    found = artefact.config.get("net")
    if found != name:
        raise ArtefactError(artefact.path, f"holds the '{found}' net, expected the '{name}' net")
    try:
        net = MLP.from_arrays(artefact.group("net"))
    except ValueError as err:
        raise ArtefactError(artefact.path, f"bad layers: {err}") from None
    if cfg is not None:
        _check_world(artefact, cfg)
    return net, artefact


def load_brain(weights_dir: os.PathLike | str,
               cfg: WorldConfig) -> tuple[Brain, list[InputRef]]:
    """Read ``<net>.h5`` for the four nets (checked: right net, same world) and their refs."""
    folder = Path(weights_dir)
    return load_brain_files({name: folder / f"{name}.h5" for name in NETS}, cfg)


def load_brain_files(paths: dict[str, Path], cfg: WorldConfig) -> tuple[Brain, list[InputRef]]:
    """The brain from one file per net (``paths``: net name -> file; checked as
    :func:`load_brain` checks them), and the files' refs in the nets' order."""
    nets, refs = {}, []
    for name in NETS:
        nets[name], _ = read_weights(paths[name], name, cfg)
        refs.append(input_ref(paths[name]))
    return Brain(**nets), refs


def _check_world(artefact: Artefact, cfg: WorldConfig) -> None:
    try:
        trained_for = from_dict(WorldConfig, artefact.config.get("world", {}))
    except (TypeError, ValueError) as err:
        raise ArtefactError(artefact.path, f"unreadable world config: {err}") from None
    if trained_for != cfg:
        differ = sorted(k for k, v in cfg.to_dict().items() if trained_for.to_dict()[k] != v)
        raise ArtefactError(artefact.path,
                            f"was trained in another world config (differs in {', '.join(differ)})")
