"""Evolution speed: evaluations/s with 1 and 2 workers, and an evaluation against bare physics.

Side by side in one run, on the shipped low trace (20 s), with the golden weights:
(a) the same 12 mutants of one run with 1 worker and with 2 workers: mutants/s of each and
    their ratio, for both comparisons (``stored``, the default and the paper's rule: the second
    worker evaluates the next generation speculatively; ``mean``: each generation also replays
    the parent, so 2 workers run a mutant and its parent side by side);
(b) one evaluation of the initial chromosome against the bare ``space.step`` calls it contains
    (ticks x substeps on an identical world): the ratio is the cost of sensors, nets, n-flops
    and our tick around pymunk.
"""

from __future__ import annotations

import time
from pathlib import Path

from anc_cli.config import ControllerConfig
from anc_cli.evolve.climber import ClimbState, HillClimber, StopRule
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.driver import Evaluator, run
from anc_cli.evolve.fitness import Problem, evaluate
from anc_cli.sim.world import World
from anc_cli.stages.evolve import initial_of, layout_of, load_problem

ROOT = Path(__file__).parent.parent
EVALUATIONS = 12


def problem() -> Problem:
    return load_problem(ROOT / "traces" / "low.h5", ROOT / "tests" / "golden",
                        ControllerConfig(), seed=0)[0]


def mutants_per_second(p: Problem, workers: int, cfg: EvolveConfig) -> float:
    genes = initial_of(p)
    state = ClimbState.start(genes, evaluate(p, genes, 0), cfg)
    widths = cfg.widths(layout_of(p))
    with Evaluator(p, workers) as evaluator:
        evaluator.map(HillClimber(cfg, state, 0, widths).ask())  # warm the pool up
        start = time.perf_counter()
        run(HillClimber(cfg, state, 0, widths), evaluator, StopRule(evaluations=EVALUATIONS))
        return EVALUATIONS / (time.perf_counter() - start)


def one_evaluation_against_bare_physics(p: Problem) -> tuple[float, float, int]:
    genes = initial_of(p)
    start = time.perf_counter()
    result = evaluate(p, genes, 0)
    full = time.perf_counter() - start
    world = World(p.trace.world, p.trace.ball_start)
    dt = p.trace.world.control_dt / p.trace.world.substeps
    steps = result.ticks * p.trace.world.substeps
    start = time.perf_counter()
    for _ in range(steps):
        world.space.step(dt)
    return full, time.perf_counter() - start, result.ticks


def main() -> None:
    p = problem()
    for compare in ("mean", "stored"):
        cfg = EvolveConfig(compare=compare)
        one, two = mutants_per_second(p, 1, cfg), mutants_per_second(p, 2, cfg)
        print(f"{compare:6s} mutants/s, 1 worker: {one:6.2f}   2 workers: {two:6.2f}   "
              f"ratio 2/1: {two / one:5.2f}")
    full, bare, ticks = one_evaluation_against_bare_physics(p)
    print(f"one evaluation: {ticks} ticks in {full:.3f} s; bare physics of those ticks "
          f"{bare:.3f} s; ratio {full / bare:5.2f}")


if __name__ == "__main__":
    main()
