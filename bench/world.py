"""World speed: control ticks per second, and a full tick against the bare physics inside it.

Side by side in one run, on two identical worlds with the ball squeezed and a wave running:
(a) ``World.step`` plus a sensor read (what a controller tick costs the world);
(b) the same number of bare chipmunk steps (``World._step``: chipmunk's own call, without
pymunk's ``space.step`` wrapper, as the world steps it).
Prints physics steps/s for both and the ratio (a)/(b): the overhead of our tick around pymunk.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.baselines import Wave
from anc_cli.sim.bots import record_bot
from anc_cli.sim.trace import TracePlayer
from anc_cli.sim.world import World

TICKS = 1200
QUICK_TICKS = 30  # --quick: the same code path, briefly (the tests)


def squeezed_world(cfg: WorldConfig, ticks: int) -> tuple[World, TracePlayer]:
    trace, _ = record_bot("low", cfg, 0, 3.0 + ticks * cfg.control_dt)
    world = World(cfg, trace.ball_start)
    player = TracePlayer(trace)
    while not world.released:
        action, release = player.act(world)
        if release:
            world.release()
        world.step(np.full(cfg.n_joints, 0.5), action)
    return world, player


def full_ticks(cfg: WorldConfig, ticks: int) -> float:
    world, player = squeezed_world(cfg, ticks)
    wave = Wave(cfg)
    start = time.perf_counter()
    for _ in range(ticks):
        world.sensors()
        world.step(wave.act(world), player.act(world)[0])
    return time.perf_counter() - start


def bare_steps(cfg: WorldConfig, ticks: int) -> float:
    world, _ = squeezed_world(cfg, ticks)
    dt, step = cfg.control_dt / cfg.substeps, world._step
    start = time.perf_counter()
    for _ in range(ticks * cfg.substeps):
        step(dt)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="World speed, side by side in one run.")
    parser.add_argument("--quick", action="store_true",
                        help="the same code path, briefly (the tests)")
    quick = parser.parse_args(argv).quick
    ticks, repeats = (QUICK_TICKS, 1) if quick else (TICKS, 3)
    cfg = WorldConfig()
    steps = ticks * cfg.substeps
    full, bare = float("inf"), float("inf")
    for _ in range(repeats):  # in turn: a slow spell of the machine hits both alike
        full = min(full, full_ticks(cfg, ticks))
        bare = min(bare, bare_steps(cfg, ticks))
    print(f"control ticks/s (full tick + sensors): {ticks / full:10.0f}")
    print(f"physics steps/s inside full ticks:     {steps / full:10.0f}")
    print(f"physics steps/s, bare chipmunk steps:  {steps / bare:10.0f}")
    print(f"ratio full tick / bare steps:          {full / bare:10.3f}")
    print(f"simulated seconds per wall second:     {ticks * cfg.control_dt / full:10.1f}")


if __name__ == "__main__":
    main()
