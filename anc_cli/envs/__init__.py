"""The coconut dance as a Gymnasium environment, ``anc/CoconutDance-v0`` (:mod:`.coconut`).

``register`` puts it in Gymnasium's registry; the package's root calls it when ``anc_cli`` is
imported, so ``gym.make("anc/CoconutDance-v0", trace="traces/low.h5")`` works after
``import anc_cli``. Gymnasium is imported here and nowhere else.

May import: the leaves, :mod:`anc_cli.sim`, :mod:`anc_cli.store`, :mod:`anc_cli.view` and
:mod:`anc_cli.stages`.
"""

from __future__ import annotations

ENV_ID = "anc/CoconutDance-v0"


def register() -> None:
    """Register ``anc/CoconutDance-v0`` with Gymnasium (once; nothing without Gymnasium)."""
    try:
        from gymnasium.envs.registration import register as gym_register
        from gymnasium.envs.registration import registry
    except ImportError:
        return
    if ENV_ID not in registry:
        gym_register(id=ENV_ID, entry_point="anc_cli.envs.coconut:CoconutDanceEnv")
