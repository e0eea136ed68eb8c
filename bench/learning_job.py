"""The live learning budget: how fast a learning job learns, side by side in one run.

    python bench/learning_job.py [--start artefacts/evolved-high-partners.h5]
                                 [--evaluations 80] [--quick]

A learning job is what ``anc serve --learn`` runs after a person's game
(:func:`anc_cli.stages.learning.run_job`: ``anc evolve --preset live --start PARENT`` on their
last games), here on a real Dask ``LocalCluster`` of 127.0.0.1 workers as the server runs it,
with the person's games played by the shipped passive partners
(``traces/low/held-out/bot-15*.h5``, 20-s games). Each job gets the same mutant budget
(``--evaluations``, the live preset's 80 by default) and no clock, so the jobs are the same
work whatever the machine; the time is from submitting a job to its result (its traces and
nets loaded, its checkpoints written). Prints

    learning job, N games: S s for E mutants (R mutants/s, G games/s)      (N = 1, 4, 8)
    evaluations/s/core (live job, 4 games): Z
    evaluations/s/core (2 jobs at once on 2 workers, 4 games each): Z2 (2 workers/1: Y)

an evaluation being one mutant's games (all N, fewer where a mutant's race is lost: the
games played are counted too), and the seconds a job takes growing with the games it learns
from. The two jobs at once are the 4-game job twice (the same seed: the same work), so the
ratio is the second core's alone. Without ``--start`` (or with
``--quick``) the parent is a one-mutant run of the live preset on the golden nets, made first.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from anc_cli.evolve.jobs import JobCluster
from anc_cli.stages.learning import LIVE_PRESET, LearnJob, nets_folder, run_job

ROOT = Path(__file__).resolve().parents[1]
GAMES = sorted((ROOT / "traces" / "low" / "held-out").glob("bot-15*.h5"))  # a person's games
START = ROOT / "artefacts" / "evolved-high-partners.h5"


def golden_parent(folder: Path) -> Path:
    """A one-mutant run of the live preset on a passive partner, with the golden nets."""
    import dataclasses

    from anc_cli.evolve.presets import PRESETS
    from anc_cli.stages.evolve import EvolveRequest, evolve_experiment

    evolve, controller, stop = PRESETS[LIVE_PRESET].configs()
    out = folder / "parent.h5"
    evolve_experiment(EvolveRequest(traces=(GAMES[0],), weights_dir=ROOT / "tests" / "golden",
                                    out=out, seed=0, workers=1, evolve=evolve,
                                    controller=controller,
                                    stop=dataclasses.replace(stop, evaluations=1),
                                    preset=LIVE_PRESET))
    return out


def job(parent: Path, games: int, evaluations: int, out: Path, seed: int = 1) -> LearnJob:
    return LearnJob(games=tuple(GAMES[:games]), parent=parent, weights_dir=nets_folder(parent),
                    out=out, seed=seed, generation=1, evaluations=evaluations)


def run_at_once(cluster: JobCluster, jobs: list[LearnJob]) -> tuple[float, int, int]:
    """Seconds from submitting ``jobs`` (all at once) to the last result, the mutants they
    evaluated and the games those played (less the games their races cut short)."""
    start = time.perf_counter()
    futures = [cluster.submit(run_job, each, key=f"bench-{each.out.name}") for each in jobs]
    results = [future.result() for future in futures]
    mutants = sum(r["evaluations"] for r in results)
    games = sum(r["evaluations"] * len(each.games) - r.get("games_raced_out", 0)
                for r, each in zip(results, jobs, strict=True))
    return time.perf_counter() - start, mutants, games


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--start", type=Path, default=None,
                        help="the parent robot (default: artefacts/evolved-high-partners.h5 "
                             "where make all made it, else a golden-net run)")
    parser.add_argument("--evaluations", type=int, default=80,
                        help="mutants a job (the live preset's budget)")
    parser.add_argument("--quick", action="store_true", help="1 mutant a job (the tests)")
    args = parser.parse_args(argv)
    evaluations = 1 if args.quick else args.evaluations
    with tempfile.TemporaryDirectory(prefix="anc-bench-job-") as tmp:
        folder = Path(tmp)
        start = args.start or (START if START.is_file() and not args.quick else None)
        parent = start or golden_parent(folder)
        rates = {}
        with JobCluster(workers=1) as one:
            run_at_once(one, [job(parent, 1, 1, folder / "warm.h5")])  # the worker warm
            for games in (1, 4, 8):
                seconds, mutants, played = run_at_once(one, [job(parent, games, evaluations,
                                                                    folder / f"one-{games}.h5")])
                rates[games] = mutants / seconds
                print(f"learning job, {games} games: {seconds:.1f} s for {mutants} mutants "
                      f"({mutants / seconds:.2f} mutants/s; {played} games played, "
                      f"{played / seconds:.1f} a second)", flush=True)
        print(f"evaluations/s/core (live job, 4 games): {rates[4]:.2f}", flush=True)
        with JobCluster(workers=2) as two:
            run_at_once(two, [job(parent, 1, 1, folder / f"warm-{k}.h5") for k in (1, 2)])
            # the 4-game job of before, twice at once (two people's jobs, the same work)
            seconds, mutants, _ = run_at_once(two, [job(parent, 4, evaluations,
                                                        folder / f"two-{k}.h5")
                                                    for k in (1, 2)])
        per_core = mutants / seconds / 2
        print(f"evaluations/s/core (2 jobs at once on 2 workers, 4 games each): "
              f"{per_core:.2f} (2 workers/1: {2 * per_core / rates[4]:.2f})")


if __name__ == "__main__":
    main()
