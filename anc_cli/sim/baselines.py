"""Reference controllers with no neural nets: ``straight`` and ``wave``.

A controller maps the world's state each tick to the robot's muscle outputs u, shape (n_joints,)
in [0, 1], through ``act(world)``.

- ``straight`` holds every u = 0.5: the robot stands straight and still.
- ``wave`` stands straight until the ball is released, then runs the bump of
  :func:`anc_cli.sim.waveform.wave_table` up the body from the floor, one joint every
  ``timing_period`` ticks, starting again at the bottom when it has run off the top.
"""

from __future__ import annotations

import numpy as np

from anc_cli.config import ControllerConfig, WorldConfig
from anc_cli.sim.episode import Controller
from anc_cli.sim.waveform import wave_table
from anc_cli.sim.world import World


class Straight:
    """Every muscle output 0.5."""

    name = "straight"

    def __init__(self, cfg: WorldConfig, controller_cfg: ControllerConfig | None = None) -> None:
        self._outputs = np.full(cfg.n_joints, 0.5)

    def act(self, world: World) -> np.ndarray:
        return self._outputs


class Wave:
    """A travelling bump up the body, one joint per timing period, from the ball's release on."""

    name = "wave"

    def __init__(self, cfg: WorldConfig, controller_cfg: ControllerConfig | None = None) -> None:
        self._period = (controller_cfg or ControllerConfig()).timing_period
        self._table = wave_table(cfg.n_joints, cfg.wave_joints)
        self._straight = np.full(cfg.n_joints, 0.5)

    def position(self, world: World) -> int | None:
        """The wave position this tick, or None before the release."""
        if world.release_tick is None:
            return None
        return (world.tick - world.release_tick) // self._period % len(self._table)

    def act(self, world: World) -> np.ndarray:
        position = self.position(world)
        return self._straight if position is None else self._table[position]


BASELINES = {"straight": Straight, "wave": Wave}


def make_baseline(name: str, cfg: WorldConfig,
                  controller_cfg: ControllerConfig | None = None) -> Controller:
    """A baseline controller by name (KeyError for an unknown one)."""
    return BASELINES[name](cfg, controller_cfg)


# ------------------------------------------------------------------ partner ids
# What a game's partner is called wherever a game is set up, recorded or read back (the page,
# a study file, a saved game): ``baseline:NAME`` for a reference robot, ``robot:STEM`` for an
# evolved run's file (never a path: the page names nothing on the server's disk).
BASELINE_PREFIX, ROBOT_PREFIX = "baseline:", "robot:"
BASELINE_IDS = tuple(f"{BASELINE_PREFIX}{name}" for name in BASELINES)


def baseline_id(name: str) -> str:
    return f"{BASELINE_PREFIX}{name}"


def robot_id(stem: str) -> str:
    return f"{ROBOT_PREFIX}{stem}"


def baseline_of(partner_id: str) -> str | None:
    """The baseline a partner id names (None: not a known baseline's id)."""
    name = partner_id.removeprefix(BASELINE_PREFIX)
    return name if partner_id.startswith(BASELINE_PREFIX) and name in BASELINES else None
