"""The robots a person plays beside in ``anc serve``: a reference robot or an evolved run,
each loaded once, when the server starts.

An evolved robot is loaded with :func:`anc_cli.stages.replay.live_robot`: its chromosome, its
nets (found by their hash beside the run, wherever the server was started) and its world, not
its training traces. It is kept with the sha256 of its file, which every game played beside it
records: a game names its robot by its bytes, not by a path that may hold another file later.
Ids are :mod:`anc_cli.sim.baselines`' (``baseline:NAME``, ``robot:STEM``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from anc_cli.config import WorldConfig
from anc_cli.sim.baselines import BASELINES, baseline_id, make_baseline, robot_id
from anc_cli.sim.episode import Controller
from anc_cli.stages.replay import LiveRobot, live_robot
from anc_cli.store.format import ArtefactError, read_header


@dataclass(frozen=True)
class Partner:
    """A robot a person can play beside: a baseline (``robot`` None) or an evolved run's best,
    loaded."""

    id: str  # what the page names it by (never a path)
    name: str
    robot: LiveRobot | None = None
    baseline: str = "straight"

    @property
    def artefact(self) -> Path | None:
        return None if self.robot is None else self.robot.path

    def describe(self) -> dict[str, str]:
        return {"id": self.id, "name": self.name}

    def play(self, world: WorldConfig | None = None) -> tuple[Controller, WorldConfig]:
        """A controller for one game and the world it plays in: the robot's own, or for a
        baseline ``world`` (default: the shipped world)."""
        if self.robot is not None:
            return self.robot.controller(), self.robot.world
        cfg = world or WorldConfig()
        return make_baseline(self.baseline, cfg), cfg


def baseline_partner(name: str) -> Partner:
    """The reference robot ``name`` (KeyError for an unknown one)."""
    if name not in BASELINES:
        raise KeyError(name)
    return Partner(baseline_id(name), f"{name} (baseline)", None, name)


def robot_partner(path: Path, sha256: str | None = None) -> Partner:
    """The evolved run at ``path``, loaded (ArtefactError, one line, when it cannot be: not a
    run, a net not found, or with ``sha256`` another file than the one named)."""
    if read_header(path)["anc_kind"] != "evolution":
        raise ArtefactError(path, "is not an evolution artefact (a robot to play beside)")
    robot = live_robot(path)
    if sha256 is not None and robot.sha256 != sha256:
        raise ArtefactError(path, "changed since the server started (sha256)")
    return Partner(robot_id(path.stem), path.stem, robot)


def partners_in(robots: Path | None) -> list[Partner]:
    """The baselines, then every evolution artefact in ``robots`` (sorted by name), each
    loaded: a file that is not an artefact is no partner; a run that cannot be loaded is an
    ArtefactError (the server does not start offering a robot that cannot play)."""
    found = [baseline_partner(name) for name in BASELINES]
    if robots is None:
        return found
    for path in sorted(robots.glob("*.h5")):
        try:
            kind = read_header(path)["anc_kind"]
        except ArtefactError:  # not an artefact: not a partner
            continue
        if kind == "evolution":
            found.append(robot_partner(path))
    return found
