"""One participant's lineage of robots, on disk: what they played, beside which robot, and
the robots learnt from their games.

A lineage lives in ``OUT/learning/<participant>/``:

- ``lineage.json`` (written atomically): the start robot (path, sha256), each robot met
  (``robot-<v>.h5``, its sha256, the job and games it was learnt from, how far that job
  had got) and each game (its file, the robot version it was played beside, its outcome, the
  ball's top height in m, the robot's wave amount);
- ``job-<g>.h5``: learning job g's evolution artefact, written by the job at each checkpoint
  (its inputs name the games and the parent robot by sha256);
- ``robot-<v>.h5``: a byte copy of a job's artefact as it stood when the participant met it
  (version 0 is the start robot, where it lies).

Everything a restarted server needs is there: a lineage goes on from its last robot.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from anc_cli.atomic import atomic_path, write_text
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import ArtefactError, sha256_file

INDEX = "lineage.json"
FORMAT = 1  # lineage.json's layout


@dataclass
class Robot:
    """A robot the participant met: version ``v`` (0: the start), its file and sha256, the
    job that made it (None for the start), the game numbers it learnt from, the job's
    evaluations when it was taken and whether the job had finished."""

    version: int
    path: str
    sha256: str
    job: int | None = None
    learnt_from: list[int] = field(default_factory=list)
    evaluations: int = 0
    done: bool = True
    parent_sha256: str | None = None

    def label(self) -> str:
        """What the page says of it: ``robot 3, learnt from your games 1-2``."""
        if self.version == 0 or not self.learnt_from:
            return f"robot {self.version}, the one you started beside"
        first, last = self.learnt_from[0], self.learnt_from[-1]
        games = f"game {first}" if first == last else f"games {first}-{last}"
        return f"robot {self.version}, learnt from your {games}"


@dataclass
class Game:
    """A game the participant played: its number (from 1), file, robot version, outcome
    (None: undecided), the ball's top height (m) and the robot's wave amount (mean |u-0.5|)."""

    number: int
    path: str
    robot: int
    outcome: str | None
    top_height_m: float
    wave_activity: float
    finished: bool = True
    wait_s: float | None = None  # from the game before's end to this one's first frame


@dataclass
class Lineage:
    """A participant's robots and games (``folder``: where they are kept)."""

    participant: str
    folder: Path
    robots: list[Robot]
    games: list[Game] = field(default_factory=list)

    @classmethod
    def begin(cls, participant: str, folder: Path, start: Path, sha256: str) -> Lineage:
        return cls(participant, folder, [Robot(0, str(start), sha256)])

    @property
    def current(self) -> Robot:
        return self.robots[-1]

    def robot_path(self, robot: Robot) -> Path:
        """Where ``robot``'s file is (the start robot's path as given)."""
        path = Path(robot.path)
        return path if robot.version == 0 else self.folder / path

    def job_path(self, job: int) -> Path:
        return self.folder / f"job-{job}.h5"

    def jobs(self) -> list[int]:
        """The numbers of the jobs whose artefacts are on disk, in order."""
        return sorted(int(path.stem.split("-")[1]) for path in self.folder.glob("job-*.h5"))

    def finished_games(self) -> list[Game]:
        return [game for game in self.games if game.finished]

    def take(self, job: int, learnt_from: list[int]) -> Robot | None:
        """Meet job ``job``'s robot as it stands (its last checkpoint): a new version, copied
        into the lineage; None when the job has no checkpoint yet or it is the robot met
        last."""
        source = self.job_path(job)
        if not source.is_file():
            return None
        version = len(self.robots)
        target = self.folder / f"robot-{version}.h5"
        with atomic_path(target) as tmp:
            shutil.copyfile(source, tmp)
        sha = sha256_file(target)
        if sha == self.current.sha256 or any(r.sha256 == sha for r in self.robots):
            target.unlink()
            return None
        try:
            record = read_evolution(target)
        except ArtefactError:
            target.unlink()
            return None
        parent = next((ref.sha256 for ref in record.inputs if ref.kind == "evolution"), None)
        robot = Robot(version, target.name, sha, job, list(learnt_from),
                      record.state.evaluations, record.done, parent)
        self.robots.append(robot)
        return robot

    def save(self) -> None:
        data = {"format": FORMAT, "participant": self.participant,
                "robots": [asdict(r) for r in self.robots],
                "games": [asdict(g) for g in self.games]}
        self.folder.mkdir(parents=True, exist_ok=True)
        write_text(self.folder / INDEX, json.dumps(data, indent=1))

    @classmethod
    def load(cls, folder: Path) -> Lineage | None:
        """The lineage kept in ``folder`` (None when it has none; ValueError, one line, for
        an index this version cannot read)."""
        index = folder / INDEX
        if not index.is_file():
            return None
        try:
            data: dict[str, Any] = json.loads(index.read_text())
        except (OSError, ValueError) as err:
            raise ValueError(f"{index}: not a lineage index ({err})") from None
        if data.get("format") != FORMAT:
            raise ValueError(f"{index}: lineage format {data.get('format')}, this anc reads "
                             f"{FORMAT}")
        return cls(data["participant"], folder, [Robot(**r) for r in data["robots"]],
                   [Game(**g) for g in data["games"]])

    def curve(self) -> list[dict[str, Any]]:
        """The participant's games so far, for the page: number, outcome, top height (m),
        wave amount and the robot version beside them."""
        return [{"game": g.number, "outcome": g.outcome, "top_height_m": g.top_height_m,
                 "wave_activity": g.wave_activity, "robot": g.robot} for g in self.games]
