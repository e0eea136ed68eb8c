"""World speed: control ticks per second, and a full tick against the bare physics inside it.

Side by side in one run, on two identical worlds with the ball squeezed and a wave running:
(a) ``World.step`` plus a sensor read (what a controller tick costs the world);
(b) the same number of bare ``space.step`` calls.
Prints physics steps/s for both and the ratio (a)/(b): the overhead of our tick around pymunk.
"""

from __future__ import annotations

import time

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.baselines import Wave
from anc_cli.sim.bots import record_bot
from anc_cli.sim.trace import TracePlayer
from anc_cli.sim.world import World

TICKS = 1200


def squeezed_world(cfg: WorldConfig) -> tuple[World, TracePlayer]:
    trace, _ = record_bot("low", cfg, 0, 3.0 + TICKS * cfg.control_dt)
    world = World(cfg, trace.ball_start)
    player = TracePlayer(trace)
    while not world.released:
        action, release = player.act(world)
        if release:
            world.release()
        world.step(np.full(cfg.n_joints, 0.5), action)
    return world, player


def full_ticks(cfg: WorldConfig) -> float:
    world, player = squeezed_world(cfg)
    wave = Wave(cfg)
    start = time.perf_counter()
    for _ in range(TICKS):
        world.sensors()
        world.step(wave.act(world), player.act(world)[0])
    return time.perf_counter() - start


def bare_steps(cfg: WorldConfig) -> float:
    world, _ = squeezed_world(cfg)
    dt = cfg.control_dt / cfg.substeps
    start = time.perf_counter()
    for _ in range(TICKS * cfg.substeps):
        world.space.step(dt)
    return time.perf_counter() - start


def main() -> None:
    cfg = WorldConfig()
    steps = TICKS * cfg.substeps
    full = min(full_ticks(cfg) for _ in range(3))
    bare = min(bare_steps(cfg) for _ in range(3))
    print(f"control ticks/s (full tick + sensors): {TICKS / full:10.0f}")
    print(f"physics steps/s inside full ticks:     {steps / full:10.0f}")
    print(f"physics steps/s, bare space.step:      {steps / bare:10.0f}")
    print(f"ratio full tick / bare steps:          {full / bare:10.3f}")
    print(f"simulated seconds per wall second:     {TICKS * cfg.control_dt / full:10.1f}")


if __name__ == "__main__":
    main()
