"""Live learning's service: each participant's lineage, and the jobs that renew its robot.

The server hands a :class:`Learner` each finished game (:meth:`Learner.game_played`) and asks
it for the robot a participant plays next (:meth:`Learner.robot_for`); it knows nothing of
websockets. After a game, a job (:mod:`anc_cli.stages.learning`) evolves the lineage's last
robot on the participant's last ``window`` finished games, on the Dask cluster (never in the
serving process); one job at a time per participant, the cluster sharing its workers among
them. The next game starts at once, beside the best robot the running job has found so far
(its last checkpoint): the page never waits on learning.

Thread safety: the methods are called from the server's threads and the jobs' callbacks
from Dask's; one lock guards the lineages.
"""

from __future__ import annotations

import hashlib
import logging
import threading
import time
import uuid
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from anc_cli.learn.lineage import Game, Lineage, Robot
from anc_cli.seeding import learning_seed
from anc_cli.stages.learning import LearnJob, nets_folder, run_job

if TYPE_CHECKING:  # (Dask is imported where a cluster is made: anc_cli.web.server)
    from anc_cli.evolve.jobs import JobCluster

LOG = logging.getLogger("anc.serve")
WINDOW = 4  # the games a job learns from: the participant's last finished ones
ACTIVE_GAMES = 3  # a participant whose last game ended within this many game lengths plays on
JOB_SHARE = 0.75  # a job's clock, in game lengths: it ends (its start-up and last mutant
# included) before the game played beside it does, so the next job learns from that game
# (with a clock of one game length the robot lagged a game behind: bench/learn.py, 2026-12-25)


@dataclass
class Running:
    job: int  # its number: the count of finished games it learns from
    future: Future


class Learner:
    """The lineages kept in ``out_dir / "learning"`` and their jobs on ``cluster``; each job's
    seed derives from ``seed``, the participant and the job's number. A job learns from the
    last ``window`` finished games, for ``evaluations`` mutants (None: the live preset's) or
    ``seconds`` (None: no clock), whichever ends first."""

    def __init__(self, cluster: JobCluster, out_dir: Path, seed: int = 0,
                 window: int = WINDOW, evaluations: int | None = None,
                 seconds: float | None = None) -> None:
        self.cluster, self.folder, self.seed = cluster, Path(out_dir) / "learning", seed
        self.window, self.evaluations, self.seconds = window, evaluations, seconds
        self._lock = threading.Lock()
        self._lineages: dict[str, Lineage] = {}
        self._running: dict[str, Running] = {}
        self._tried: set[tuple[str, int]] = set()  # (participant, job) submitted: never twice
        self._last_seen: dict[str, float] = {}  # each participant's last game start or end
        # (monotonic s): who plays now
        self._closing = False

    # ----------------------------------------------------------------- the server's calls
    def robot_for(self, participant: str, start: Path, sha256: str,
                  wait_s: float = 0.0) -> tuple[Path, Robot]:
        """The robot ``participant`` plays next (its file and lineage entry): the running
        job's best so far, else the last job's, else the last robot met (a new lineage
        starts at ``start``, whose file has ``sha256``). A job that runs and has not yet
        written its first checkpoint is given up to ``wait_s`` seconds to (the server's
        countdown: a game goes on from the games just played)."""
        self._first_checkpoint(participant, wait_s)
        with self._lock:
            self._last_seen[participant] = time.monotonic()
            lineage = self._lineage(participant, start, sha256)
            newest = self._newest_job(lineage)
            if newest is not None:
                lineage.take(*newest)
            lineage.save()
            return lineage.robot_path(lineage.current), lineage.current

    def game_played(self, participant: str, game: Game) -> None:
        """Keep a game of ``participant``'s (played beside their lineage's robot
        ``game.robot``) and start a job on it if none of theirs runs."""
        with self._lock:
            lineage = self._lineages.get(participant)
            if lineage is None:
                return  # (not a learning participant's game)
            lineage.games.append(game)
            lineage.save()
            self._last_seen[participant] = time.monotonic()
            self._submit_if_idle(lineage)

    def _first_checkpoint(self, participant: str, wait_s: float) -> None:
        """Until ``participant``'s running job has written its artefact, it has ended, or
        ``wait_s`` seconds have passed."""
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            with self._lock:
                running = self._running.get(participant)
                lineage = self._lineages.get(participant)
                if running is None or lineage is None or \
                        lineage.job_path(running.job).is_file():
                    return
            time.sleep(0.05)

    def lineage(self, participant: str) -> Lineage | None:
        with self._lock:
            return self._lineages.get(participant) or self._loaded(participant)

    def running(self, participant: str) -> bool:
        with self._lock:
            return participant in self._running

    def wait(self, participant: str, timeout_s: float | None = None) -> None:
        """Until ``participant``'s running job (and any it starts) has ended (for tests and
        benchmarks)."""
        while True:
            with self._lock:
                running = self._running.get(participant)
            if running is None:
                return
            try:
                running.future.result(timeout=timeout_s)
            except Exception:  # (its failure is logged by its callback)
                pass
            with self._lock:
                if self._running.get(participant) is running:
                    return  # (its callback has not run yet: it will start no other)

    def close(self) -> None:
        """Stop the cluster (the jobs running end; their last checkpoints are kept, and a
        restarted server's lineages go on from them)."""
        with self._lock:
            self._closing = True
        self.cluster.close()

    # ----------------------------------------------------------------- inside
    def _loaded(self, participant: str) -> Lineage | None:
        lineage = Lineage.load(self.folder / participant)
        if lineage is not None:
            self._lineages[participant] = lineage
        return lineage

    def _lineage(self, participant: str, start: Path, sha256: str) -> Lineage:
        lineage = self._lineages.get(participant) or self._loaded(participant)
        if lineage is None:
            lineage = Lineage.begin(participant, self.folder / participant, start, sha256)
            self._lineages[participant] = lineage
        return lineage

    def _newest_job(self, lineage: Lineage) -> tuple[int, list[int]] | None:
        """The newest job of the lineage that has an artefact (the running one once it has
        checkpointed, else the last one on disk, from before a restart too) with the games
        it learns from: the robot to take. None when none is as new as the robot met last
        (the same job's newer checkpoint is taken: :meth:`Lineage.take` skips an unchanged
        one)."""
        jobs = lineage.jobs()
        if not jobs or jobs[-1] < (lineage.current.job or 0):
            return None
        return jobs[-1], self._learnt_from(lineage, jobs[-1])

    def _learnt_from(self, lineage: Lineage, job: int) -> list[int]:
        """The game numbers job ``job`` learns from: the last ``window`` of the first ``job``
        finished games."""
        return [g.number for g in lineage.finished_games()[:job][-self.window:]]

    def _parent(self, lineage: Lineage) -> Path:
        """Where a new job starts: the newest job's artefact (it carries on that search's
        best), else the robot the lineage started at."""
        jobs = lineage.jobs()
        return lineage.job_path(jobs[-1]) if jobs else lineage.robot_path(lineage.robots[0])

    def _submit_if_idle(self, lineage: Lineage) -> None:
        participant = lineage.participant
        finished = lineage.finished_games()
        job = len(finished)
        if participant in self._running or job == 0 or lineage.job_path(job).exists() \
                or (participant, job) in self._tried:
            return
        self._tried.add((participant, job))
        games = finished[-self.window:]
        start = lineage.robot_path(lineage.robots[0])
        learn = LearnJob(games=tuple(Path(g.path) for g in games), parent=self._parent(lineage),
                         weights_dir=nets_folder(start), out=lineage.job_path(job),
                         seed=learning_seed(self.seed, _number(participant), job),
                         generation=job, evaluations=self.evaluations,
                         seconds=self._job_seconds())
        future = self.cluster.submit(run_job, learn,
                                     key=f"learn-{participant}-{job}-{uuid.uuid4().hex[:8]}")
        self._running[participant] = Running(job, future)
        future.add_done_callback(lambda done: self._ended(participant, done))

    def _job_seconds(self) -> float | None:
        """A job's clock: a game's length, shared fairly when more participants play than
        the cluster has workers: each active one (whose last game began or ended within
        three game lengths) gets a job a game, ``JOB_SHARE * seconds * workers / active``."""
        if self.seconds is None:
            return None
        now = time.monotonic()
        active = sum(now - seen <= ACTIVE_GAMES * self.seconds
                     for seen in self._last_seen.values())
        workers = max(1, self.cluster.workers)
        return JOB_SHARE * self.seconds * min(1.0, workers / max(1, active))

    def _ended(self, participant: str, done: Future) -> None:
        with self._lock:
            self._running.pop(participant, None)
            error = done.exception()
            if self._closing:
                return  # (the server stops: the job's last checkpoint is kept)
            if error is not None:
                LOG.error("anc serve: a learning job of %s failed: %s: %s (they play on "
                          "beside their last robot)", participant, type(error).__name__,
                          str(error).splitlines()[0] if str(error) else "")
            lineage = self._lineages.get(participant)
            if lineage is not None:
                try:
                    self._submit_if_idle(lineage)  # games that ended while it ran
                except Exception as err:  # noqa: BLE001 (a callback must not raise)
                    LOG.error("anc serve: no learning job for %s: %s", participant, err)


def _number(lineage: str) -> int:
    """A lineage's name (a participant's id, with a study's condition) as a 63-bit number,
    for its jobs' seeds: the first 8 bytes of its sha256."""
    return int.from_bytes(hashlib.sha256(lineage.encode()).digest()[:8], "big") >> 1
