"""``anc pretrain``: train the four nets of SPEC §4 (written by :mod:`anc_cli.store.weights`).

Each net draws from its own random stream, derived from the run's seed and the net's name
(:func:`anc_cli.seeding.pretrain_stream`), so ``anc pretrain wave --seed 0`` gives exactly the
wave net of ``anc pretrain all --seed 0``. The position and presence nets share one set of world
contacts (its own stream), made once per process.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from anc_cli.brain import position, presence, timing, wave
from anc_cli.brain.contacts import ContactRecipe, ContactSets
from anc_cli.brain.training import Pretrained
from anc_cli.config import WorldConfig
from anc_cli.seeding import pretrain_stream
from anc_cli.stages.contacts import make_contact_sets

Progress = Callable[[str, int, int], None]
"""Called as progress(stage, done, total); stage is a net's name or 'contacts'."""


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
        made = make_contact_sets(cfg, recipe, held_out, pretrain_stream(seed, "contacts"),
                                 progress)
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
    rng = pretrain_stream(seed, name)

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
