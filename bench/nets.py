"""What the neural blocks cost per control tick, against one world tick, side by side in one run.

The controller (issue 5) runs per tick: presence and position nets on the 48 sensors, a 5-flop
and a 3-flop tick, and (once per timing period) the timing and wave nets. Each is timed here on
single inputs, as the controller calls them, and printed with its ratio to one ``World.step``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from anc_cli.brain.mlp import forward, init_mlp
from anc_cli.brain.nflop import NFlop, NFlopConfig
from anc_cli.config import WorldConfig
from anc_cli.sim.world import World

CALLS = 3000


def per_call(action: Callable[[], object], calls: int = CALLS) -> float:
    """Best of three: seconds per call."""
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(calls):
            action()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="The neural blocks' cost per control tick.")
    parser.add_argument("--quick", action="store_true",
                        help="the same calls, a few times each (the tests)")
    calls = 10 if parser.parse_args(argv).quick else CALLS
    cfg = WorldConfig()
    rng = np.random.default_rng(0)
    world = World(cfg)
    straight = np.full(cfg.n_joints, 0.5)
    tick = per_call(lambda: world.step(straight), max(calls // 5, 2))
    sensors = rng.uniform(size=48)
    one_hot = np.eye(16)[3]
    five, three = NFlop(NFlopConfig(n=5)), NFlop(NFlopConfig(n=3))
    blocks = {
        "world tick (12 physics substeps)": tick,
        "world.sensors()": per_call(world.sensors, calls),
        "presence net 48-8-1": per_call(lambda: forward(init_presence, sensors), calls),
        "position net 48-24-16": per_call(lambda: forward(init_position, sensors), calls),
        "timing net 19-24-16": per_call(lambda: forward(init_timing, np.zeros(19)), calls),
        "wave net 16-9-16": per_call(lambda: forward(init_wave, one_hot), calls),
        "5-flop tick (10 substeps)": per_call(lambda: five.step(0.0, rng), calls),
        "3-flop tick (10 substeps)": per_call(lambda: three.step(0.0, rng), calls),
    }
    for name, seconds in blocks.items():
        print(f"{name:36s} {seconds * 1e6:9.1f} us   ratio to a world tick {seconds / tick:6.3f}")


init_presence = init_mlp([48, 8, 1], np.random.default_rng(1))
init_position = init_mlp([48, 24, 16], np.random.default_rng(2))
init_timing = init_mlp([19, 24, 16], np.random.default_rng(3))
init_wave = init_mlp([16, 9, 16], np.random.default_rng(4))

if __name__ == "__main__":
    main()
