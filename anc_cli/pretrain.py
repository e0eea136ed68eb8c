"""``anc pretrain``: train the four nets of SPEC §4 and write each as a ``weights`` artefact.

Each net draws from its own random stream, derived from the run's seed and the net's name, so
``anc pretrain wave --seed 0`` gives exactly the wave net of ``anc pretrain all --seed 0``. The
position and presence nets share one set of world contacts (its own stream), made once per
process.

A weights artefact holds ``net/W0``, ``net/b0``, ... (``W`` (inputs, outputs)), the curve
``train/loss`` (the loss above its floor per iteration), the recipe in ``config`` and, in
``summary``, every bar with its measured value, the other figures, and the seconds it took.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from anc_cli import kinds
from anc_cli.artefacts import Artefact, ArtefactError, read_artefact, write_artefact
from anc_cli.config import WorldConfig, from_dict
from anc_cli.nets import position, presence, timing, wave
from anc_cli.nets.contacts import ContactRecipe, ContactSets, make_contact_sets
from anc_cli.nets.mlp import MLP
from anc_cli.nets.training import Pretrained

NETS = ("timing", "wave", "position", "presence")
STREAMS = {"timing": 1, "wave": 2, "position": 3, "presence": 4, "contacts": 5}

Progress = Callable[[str, int, int], None]
"""Called as progress(stage, done, total); stage is a net's name or 'contacts'."""


def stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of one net (or of the contacts) for a run seed."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAMS[name],)))


def recipe_for(name: str, cfg: WorldConfig) -> Any:
    """The default recipe of net ``name`` for world ``cfg``."""
    if name == "timing":
        return timing.TimingRecipe(n=cfg.n_joints)
    if name == "wave":
        return wave.WaveRecipe.for_world(cfg)
    if name == "position":
        return position.PositionRecipe(n=cfg.n_joints)
    if name == "presence":
        return presence.PresenceRecipe(n_sensors=cfg.n_sensors)
    raise KeyError(name)


_CONTACTS: dict[tuple, ContactSets] = {}


def contact_sets(cfg: WorldConfig, recipe: ContactRecipe, held_out: ContactRecipe, seed: int,
                 progress: Callable[[int, int], None] | None = None) -> ContactSets:
    """The world contacts of a run; the last one made is kept, as position and presence share it."""
    key = (cfg, recipe, held_out, seed)
    if key not in _CONTACTS:
        made = make_contact_sets(cfg, recipe, held_out, stream(seed, "contacts"), progress)
        _CONTACTS.clear()
        _CONTACTS[key] = made
    return _CONTACTS[key]


def pretrain_net(name: str, cfg: WorldConfig, seed: int,
                 progress: Progress | None = None) -> Pretrained:
    """Make net ``name``'s training set, train it and measure its bars.

    The result's ``seconds`` is the whole wall time, world contacts included when this call
    made them.
    """
    began = time.perf_counter()
    result = _pretrain(name, cfg, seed, progress)
    result.seconds = time.perf_counter() - began
    return result


def _pretrain(name: str, cfg: WorldConfig, seed: int, progress: Progress | None) -> Pretrained:
    recipe = recipe_for(name, cfg)
    rng = stream(seed, name)

    def report(stage: str) -> Callable[[int, int], None] | None:
        return None if progress is None else lambda done, total: progress(stage, done, total)

    def iterations(done: int, total: int, loss: float) -> None:
        if progress is not None:
            progress(name, done, total)

    if name == "timing":
        return timing.pretrain(recipe, rng, iterations)
    if name == "wave":
        return wave.pretrain(recipe, rng, iterations)
    contacts = contact_sets(cfg, recipe.contacts, recipe.held_out, seed, report("contacts"))
    module = position if name == "position" else presence
    return module.pretrain(recipe, contacts, rng, iterations)


# ------------------------------------------------------------------ artefacts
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
    return write_artefact(path, kinds.WEIGHTS.kind, datasets, config=config, seed=seed,
                          meta=meta, summary=summary_of(result))


def read_weights(path: os.PathLike | str, name: str,
                 cfg: WorldConfig | None = None) -> tuple[MLP, Artefact]:
    """Read net ``name`` from a weights artefact; ArtefactError if it is another net, has
    inconsistent layers, or (with ``cfg``) was trained for another world."""
    artefact = read_artefact(path, kinds.WEIGHTS.kind)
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


def _check_world(artefact: Artefact, cfg: WorldConfig) -> None:
    try:
        trained_for = from_dict(WorldConfig, artefact.config.get("world", {}))
    except (TypeError, ValueError) as err:
        raise ArtefactError(artefact.path, f"unreadable world config: {err}") from None
    if trained_for != cfg:
        differ = sorted(k for k, v in cfg.to_dict().items() if trained_for.to_dict()[k] != v)
        raise ArtefactError(artefact.path,
                            f"was trained in another world config (differs in {', '.join(differ)})")
