"""Evolution speed, measured side by side in one run (``make bench``), on the shipped low trace
(20 s) with the golden weights. Prints the lines the speed issue's bars read:

- ``evaluation/physics ratio``: one evaluation of the initial chromosome against the
  ``space.step`` calls it contains, timed inside that game (the ball squeezed and rolling costs
  pymunk more than a world at rest), the two timed in turn, best of 14 each: 1.0 would be an
  evaluation that costs its physics and nothing more. The ratio against the same number of
  steps of a world at rest (the first release's measure) is printed beside it;
- ``workers 2/1 ratio (children 2)``: the same mutants of one run with 2 workers and with 1
  (the runs taken in turn, best of 7 each; the other workers lines best of 3), two mutants a
  generation (two independent games); the same for ``--children 1`` with both comparisons
  (``stored``, the default: the second worker evaluates the next generation speculatively;
  ``mean``: it replays the parent beside the mutant), and for ``--children 1`` against two
  partners (the shipped low trace and a training bot: two games a mutant);
- ``two cores' ceiling``: the same games played by one worker process alone and by each of
  two at once, no run around them: what this machine's second core gives, the most any
  workers ratio can read (:func:`ceiling_side_by_side`);
- ``racing``: mutants per second of a (1+1) against four low training partners, with
  ``make all``'s scoring, from a parent that wins them (every W3 row favouring *right*), its
  mutants raced (a mutant that can no longer reach the bar plays no more games) and not, in
  turn, in-process: the same run either way;
- ``racing within games``: the same against the one busy trace (``traces/high.h5``) with
  ``make all``'s experiment 1 (``--preset high``: the parent replayed beside each mutant,
  heights to 1 cm), from seed 0's initial chromosome: a mutant's game stops once its ceiling
  is below the bar;
- ``following``: the same from a robot that stands still there (its touch threshold above
  every reading: the busy human lifts the ball out alone), each mutant first followed along
  its parent's replay (:mod:`anc_cli.evolve.follow`) and not, in turn, in-process: the same
  run either way (``python bench/evolve.py racing`` measures only these three lines);
- ``tick cost per joint (8/16/32 joints)``: a full tick (world and controller) of robots of 8,
  16 and 32 joints, divided by the joints;
- the breakdown of one tick: physics, world writes (everything in ``World.step`` but the
  physics), sensors, nets (presence and position), n-flops, the rest.
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anc_cli.brain.controller import Brain, NeuralController
from anc_cli.brain.genome import GeneLayout, initial_chromosome
from anc_cli.brain.mlp import forward, init_mlp
from anc_cli.config import ControllerConfig, WorldConfig
from anc_cli.evolve.climber import ClimbState, HillClimber
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.driver import Evaluator, run
from anc_cli.evolve.fitness import Problem, evaluate, make_controller
from anc_cli.evolve.stop import StopRule
from anc_cli.sim.episode import run_episode
from anc_cli.sim.trace import Trace, TracePlayer
from anc_cli.sim.world import World
from anc_cli.stages.evolve import initial_of, layout_of, load_problem

ROOT = Path(__file__).parent.parent


@dataclass
class Budget:
    """How much each measure plays: the mutants of a run, the repeats of the bar's timings
    (noise only ever adds time; 3 were not enough on a shared machine: the ratio read 1.5 to
    2.2 in one hour), the repeats of the other lines, and the ceiling's games."""

    evaluations: int = 24
    repeats: int = 7
    turns: int = 3
    games: int = 12


FULL = Budget()
QUICK = Budget(evaluations=2, repeats=1, turns=1, games=1)  # --quick: every code path, once
RUN = Budget()  # what this run plays (main sets it)


def problem(*traces: str) -> Problem:
    """The shipped low trace's problem (or that of ``traces``, paths from the repository)."""
    paths = tuple(ROOT / t for t in traces) or (ROOT / "traces" / "low.h5",)
    return load_problem(paths, ROOT / "tests" / "golden", ControllerConfig(), seed=0)[0]


def best_of(measure: Callable[[], float], repeats: int | None = None) -> float:
    return min(measure() for _ in range(repeats or RUN.repeats))


def workers_side_by_side(p: Problem, cfg: EvolveConfig, repeats: int | None = None
                         ) -> tuple[float, float]:
    """Mutants per second of the first ``RUN.evaluations`` mutants of a run with 1 worker and
    with 2, the two runs taken in turn (best of ``repeats`` each, :func:`side_by_side`), so
    that the ratio of the two is measured side by side."""
    genes = initial_of(p)
    state = ClimbState.start(genes, evaluate(p, genes, 0), cfg)
    widths = cfg.widths(layout_of(p))
    with Evaluator(p, 1) as one, Evaluator(p, 2) as two:
        two.map(HillClimber(cfg, state, 0, widths).ask())  # warm the pool up

        def seconds(evaluator: Evaluator) -> float:
            start = time.perf_counter()
            climber = HillClimber(cfg, copy.deepcopy(state), 0, widths)
            run(climber, evaluator, StopRule(evaluations=RUN.evaluations))
            return time.perf_counter() - start

        best = side_by_side({"1": lambda: seconds(one), "2": lambda: seconds(two)},
                            repeats or RUN.turns)
    return RUN.evaluations / best["1"], RUN.evaluations / best["2"]


def _games_seconds(games: int) -> float:
    """Seconds of ``games`` evaluations of the initial chromosome (noise 1, 2, ...) in this
    process, its problem loaded first (outside the time)."""
    p = problem()
    genes = initial_of(p)
    start = time.perf_counter()
    for noise in range(1, games + 1):
        evaluate(p, genes, noise)
    return time.perf_counter() - start


def ceiling_side_by_side(games: int | None = None) -> float:
    """What two cores give over one for independent work with no run around it: ``games``
    evaluations in one worker process alone, and in each of two at once (in turn, best of 3
    each); the ratio 2 * alone / together. The workers 2/1 ratios cannot beat it: it is this
    machine's, not the code's (two busy cores of a virtual machine run slower than one)."""
    games = games or RUN.games
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_games_seconds, [1, 1]))  # both workers started and warm

        def alone() -> float:
            return pool.submit(_games_seconds, games).result()

        def together() -> float:
            start = time.perf_counter()
            list(pool.map(_games_seconds, [games, games]))
            return time.perf_counter() - start

        best = side_by_side({"alone": alone, "together": together}, RUN.turns)
    return 2.0 * best["alone"] / best["together"]


def racing_side_by_side() -> tuple[float, float, int]:
    """Mutants per second of ``RUN.evaluations`` mutants against four low training partners from
    a winning parent, raced and not (in turn, best of 3 each, one worker), and the games the
    raced run skipped."""
    partners = tuple(f"traces/low/train/bot-10{k}.h5" for k in (1, 2, 3, 4))
    paths = tuple(ROOT / t for t in partners)
    wiring = ControllerConfig(initiator_gene=True, touch_gene=True, latch_weight=1.0,
                              ball_weight=0.0)
    p = load_problem(paths, ROOT / "tests" / "golden", wiring, seed=0)[0]
    cfg = EvolveConfig(win_height="exit", effort_cost=0.02)  # make all's climber
    layout = layout_of(p)
    blocks = layout.unravel(initial_of(p))
    blocks["w3"] = np.tile([0.0, 0.0, 3.0], (p.trace.world.n_joints, 1))
    return raced_and_not(p, cfg, layout.ravel(blocks))


def busy_experiment() -> tuple[EvolveConfig, Problem]:
    """Experiment 1's climber (``--preset high``) and its problem: the busy trace alone, the
    golden nets, seed 0."""
    from anc_cli.evolve.presets import PRESETS

    cfg, wiring, _ = PRESETS["high"].configs()
    return cfg, load_problem((ROOT / "traces" / "high.h5",), ROOT / "tests" / "golden",
                             wiring, seed=0)[0]


def racing_within_games_side_by_side() -> tuple[float, float, int]:
    """Mutants per second of ``RUN.evaluations`` mutants of experiment 1's run (``--preset
    high``, seed 0, its initial chromosome) on the busy trace alone, raced within their games
    and not (in turn, best of 3 each, one worker), and the games the raced run stopped."""
    cfg, p = busy_experiment()
    return raced_and_not(p, cfg, initial_of(p))


def following_side_by_side() -> tuple[float, float, int]:
    """Mutants per second of ``RUN.evaluations`` mutants of experiment 1's run (``--preset
    high``, seed 0) from a robot that stands still, each followed along its parent's replay
    and not (in turn, best of 3 each, one worker; the same run either way, checked), and the
    mutants followed."""
    from anc_cli.brain.genome import TOUCH

    cfg, p = busy_experiment()
    layout = layout_of(p)
    blocks = layout.unravel(initial_of(p))
    blocks[TOUCH] = np.full_like(blocks[TOUCH], 5.0)  # above every summed reading: no wave
    return with_and_without(p, cfg, layout.ravel(blocks), "follow")


def raced_and_not(p: Problem, cfg: EvolveConfig, genes: np.ndarray) -> tuple[float, float, int]:
    """Mutants per second of ``RUN.evaluations`` mutants of ``genes`` under ``cfg``, raced and
    not, and the games the raced run did not play to their end (:func:`with_and_without`)."""
    return with_and_without(p, cfg, genes, "race")


def with_and_without(p: Problem, cfg: EvolveConfig, genes: np.ndarray, option: str
                     ) -> tuple[float, float, int]:
    """Mutants per second of ``RUN.evaluations`` mutants of ``genes`` under ``cfg`` with
    ``option`` ("race": mutants raced; "follow": followed along the parent's replay) and
    without (in turn, best of 3 each, one worker; the same run either way, checked), and
    what the run with it counted: the games not played to their end, or the mutants
    followed."""
    state = ClimbState.start(genes, evaluate(p, genes, 0), cfg)
    layout = layout_of(p)
    widths, grows, counted, ends = cfg.widths(layout), cfg.grows(layout), [], {}

    def seconds(on: bool) -> float:
        start = time.perf_counter()
        climber = HillClimber(cfg, copy.deepcopy(state), 0, widths, grows)
        with Evaluator(p, 1, follow=on or option != "follow") as evaluator:
            run(climber, evaluator, StopRule(evaluations=RUN.evaluations),
                race=on or option != "race")
        ends[on] = climber.state.history_evaluation
        if on:
            counted.append(evaluator.skipped if option == "race" else evaluator.followed)
        return time.perf_counter() - start

    best = side_by_side({"with": lambda: seconds(True), "without": lambda: seconds(False)},
                        RUN.turns)
    if ends[True] != ends[False]:  # (not an assert: python -O must not skip the check)
        raise RuntimeError(f"{option} changed the run")
    return RUN.evaluations / best["with"], RUN.evaluations / best["without"], counted[0]


def side_by_side(measures: dict[str, Callable[[], float]],
                 repeats: int | None = None) -> dict[str, float]:
    """The best of ``repeats`` runs of each measure, the measures taken in turn (one of each,
    then again), so that a slow spell of this shared machine hits all of them alike rather
    than the whole of one: a ratio of two of them is then measured side by side."""
    best = dict.fromkeys(measures, float("inf"))
    for _ in range(repeats or RUN.repeats):
        for name, measure in measures.items():
            best[name] = min(best[name], measure())
    return best


def evaluation_against_physics(p: Problem) -> tuple[dict[str, float], int]:
    """Seconds of one evaluation (``full``), of the chipmunk steps inside it
    (``inside``, :func:`physics_inside_once`) and of as many steps of a world at rest
    (``bare``), taken side by side; and the evaluation's ticks."""
    genes = initial_of(p)
    ticks = evaluate(p, genes, 0).ticks

    def full() -> float:
        start = time.perf_counter()
        evaluate(p, genes, 0)
        return time.perf_counter() - start

    def bare() -> float:
        world = World(p.trace.world, p.trace.ball_start)
        dt, step = p.trace.world.control_dt / p.trace.world.substeps, world._step
        start = time.perf_counter()
        for _ in range(ticks * p.trace.world.substeps):
            step(dt)
        return time.perf_counter() - start

    measures = {"full": full, "inside": lambda: physics_inside_once(p, genes), "bare": bare}
    return side_by_side(measures, 2 * RUN.repeats), ticks


def physics_inside_once(p: Problem, genes: np.ndarray) -> float:
    """Seconds spent in chipmunk's steps during one evaluation (the game ``evaluate`` plays,
    each of the world's raw steps timed, ``World._step``: chipmunk's own call, pymunk's
    wrapper not counted as physics; the timer's own cost, measured on an empty call, taken
    off)."""
    world = World(p.trace.world, p.trace.ball_start)
    watch = Stopwatch()
    world._steps = None  # each step through _step (the C loop makes the same calls)
    world._step = watch.wrap("steps", world._step)
    result = run_episode(world, TracePlayer(p.trace), make_controller(p, genes, 0),
                         p.trace.ticks)
    empty = watch.wrap("empty", lambda dt: None)
    for _ in range(result.ticks * p.trace.world.substeps):
        empty(0.0)
    return watch.spent["steps"] - watch.spent["empty"]


def physics_inside(p: Problem) -> float:
    """:func:`physics_inside_once`, best of the run's repeats."""
    genes = initial_of(p)
    return best_of(lambda: physics_inside_once(p, genes))


class Stopwatch:
    """Seconds spent in wrapped calls, by label."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = {}

    def wrap(self, label: str, call: Callable) -> Callable:
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return call(*args, **kwargs)
            finally:
                self.spent[label] = self.spent.get(label, 0.0) + time.perf_counter() - start
        return timed


def tick_breakdown(p: Problem) -> dict[str, float]:
    """Microseconds per tick of one evaluation: physics, world writes, sensors, nets, n-flops,
    the rest (the world's and the n-flops' calls timed in the game; the nets timed on the
    game's sensor readings, as the controller calls them)."""
    world = World(p.trace.world, p.trace.ball_start)
    controller = make_controller(p, initial_of(p), 0)
    watch, readings = Stopwatch(), []
    sensors = world.sensors
    world.sensors = watch.wrap("sensors", lambda: readings.append(sensors()) or readings[-1])
    world.step = watch.wrap("world", world.step)
    for flop in (controller.flop5, controller.flop3):
        flop.advance = watch.wrap("n-flops", flop.advance)
    start = time.perf_counter()
    result = run_episode(world, TracePlayer(p.trace), controller, p.trace.ticks)
    total = time.perf_counter() - start
    start = time.perf_counter()
    for reading in readings:
        forward(p.brain.presence, reading)
        forward(p.brain.position, reading)
    nets = time.perf_counter() - start
    ticks, physics = result.ticks, physics_inside(p) / result.ticks
    spent = {label: seconds / ticks for label, seconds in watch.spent.items()}
    per_tick = {"physics": physics, "world writes": spent["world"] - physics,
                "sensors": spent["sensors"], "nets": nets / ticks, "n-flops": spent["n-flops"]}
    per_tick["the rest"] = total / result.ticks - sum(per_tick.values())
    return {name: 1e6 * seconds for name, seconds in per_tick.items()}


def random_problem(n_joints: int) -> Problem:
    """A robot of ``n_joints`` with nets of the right shapes (random weights: a tick costs the
    same) on an idle trace of 4 s that releases the ball at 1 s."""
    rng = np.random.default_rng(n_joints)
    world = WorldConfig(n_joints=n_joints)
    brain = Brain(timing=init_mlp([n_joints + 3, 24, n_joints], rng),
                  wave=init_mlp([n_joints, 9, n_joints], rng),
                  position=init_mlp([3 * n_joints, 24, n_joints], rng),
                  presence=init_mlp([3 * n_joints, 8, 1], rng))
    ticks = round(4.0 / world.control_dt)
    keys = np.zeros(ticks, dtype=np.int8)
    x = world.segment_width / 2.0 + world.ball_radius + 0.002
    trace = Trace(keys, keys.copy(), release_tick=60, ball_start=(x, 0.6 * world.robot_height),
                  producer="bench", world=world)
    return Problem(traces=(trace,), brain=brain, controller=ControllerConfig(), seed=0)


def tick_cost(n_joints: int) -> float:
    """Microseconds of one full tick (world and controller, played to the trace's end)."""
    p = random_problem(n_joints)
    genes = initial_chromosome(GeneLayout.for_robot(n_joints), p.brain.wave.weights[0],
                               np.random.default_rng(0))

    def once() -> float:
        controller = NeuralController(p.brain, genes, p.trace.world, p.controller,
                                      np.random.default_rng(1))
        world = World(p.trace.world, p.trace.ball_start)
        start = time.perf_counter()
        result = run_episode(world, TracePlayer(p.trace), controller, p.trace.ticks,
                             stop_at_outcome=False)
        return (time.perf_counter() - start) / result.ticks

    return 1e6 * best_of(once)


def print_racing() -> None:
    raced, every, skipped = racing_side_by_side()
    print(f"racing against 4 partners: {raced:.2f} mutants/s raced, {every:.2f} not "
          f"(ratio {raced / every:.2f}; {skipped} of {4 * RUN.evaluations} games not played)")
    raced, every, skipped = racing_within_games_side_by_side()
    print(f"racing within games (one trace, --preset high): {raced:.2f} mutants/s raced, "
          f"{every:.2f} not (ratio {raced / every:.2f}; {skipped} of {RUN.evaluations} mutants' "
          f"games stopped)")
    followed, played, count = following_side_by_side()
    print(f"following (one trace, --preset high, a still parent): {followed:.2f} mutants/s "
          f"followed, {played:.2f} played (ratio {followed / played:.2f}; {count} of "
          f"{RUN.evaluations} mutants followed)")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Evolution speed, side by side in one run.")
    parser.add_argument("only", nargs="?", choices=["racing"],
                        help="measure only the racing and following lines")
    parser.add_argument("--quick", action="store_true",
                        help="every measure on the same code path, played once (the tests)")
    args = parser.parse_args(argv)
    global RUN
    RUN = QUICK if args.quick else FULL
    if args.only == "racing":
        print_racing()
        return
    p = problem()
    best, ticks = evaluation_against_physics(p)
    full, inside, bare = best["full"], best["inside"], best["bare"]
    print(f"one evaluation: {ticks} ticks in {full:.3f} s; its physics steps {inside:.3f} s; "
          f"as many steps of a world at rest {bare:.3f} s")
    print(f"evaluation/physics ratio: {full / inside:.2f}")
    print(f"evaluation/physics ratio against a world at rest: {full / bare:.2f}")
    # the bar's line, best of 7 (of 3, it read 1.73 to 2.06 within an hour on this machine)
    one, two = workers_side_by_side(p, EvolveConfig(children=2), RUN.repeats)
    print(f"mutants/s with --children 2, 1 worker: {one:.2f}, 2 workers: {two:.2f}")
    print(f"workers 2/1 ratio (children 2): {two / one:.2f}")
    for compare in ("stored", "mean"):
        one, two = workers_side_by_side(p, EvolveConfig(compare=compare))
        print(f"workers 2/1 ratio (children 1, {compare}): {two / one:.2f}   "
              f"({one:.2f} and {two:.2f} mutants/s)")
    print(f"two cores' ceiling (two workers' independent games against one's): "
          f"{ceiling_side_by_side():.2f}")
    pair = problem("traces/low.h5", "traces/low/train/bot-103.h5")  # two partners
    one, two = workers_side_by_side(pair, EvolveConfig())
    print(f"workers 2/1 ratio (children 1, 2 traces): {two / one:.2f}   "
          f"({one:.2f} and {two:.2f} mutants/s)")
    print_racing()
    costs = {n: tick_cost(n) for n in (8, 16, 32)}
    print("tick cost per joint (8/16/32 joints): "
          + " ".join(f"{costs[n] / n:.2f}" for n in (8, 16, 32)) + " us")
    print("tick (8/16/32 joints): " + " ".join(f"{costs[n]:.0f}" for n in (8, 16, 32)) + " us")
    parts = tick_breakdown(p)
    print("one tick, us: " + ", ".join(f"{name} {us:.1f}" for name, us in parts.items())
          + f" (total {sum(parts.values()):.1f})")


if __name__ == "__main__":
    main()
