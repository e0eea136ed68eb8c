"""What a picture of the world shows at one tick: both chains' segment axes, the ball, the floor.

A :class:`Scene` is made from a live :class:`World` or from one row of a trajectory artefact, so
the terminal view, the GIF and the interactive recorder draw the same thing the same way.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.sim.game import FLOOR_Y, exit_height

if TYPE_CHECKING:  # a scene of a trajectory needs no physics
    from anc_cli.sim.world import World


@dataclass(frozen=True)
class Box:
    """The part of the world a picture shows, m."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0


@dataclass(frozen=True)
class Scene:
    """One tick's geometry. Segments are axis end points, shape (k, 2, 2): segment, end, x/y (m)."""

    robot: np.ndarray
    wall: np.ndarray
    ball: np.ndarray  # (2,) centre, m
    ball_radius: float
    segment_width: float
    time: float  # s


def view_box(cfg: WorldConfig) -> Box:
    """A fixed frame around the robot, the wall's whole travel and the wall's top."""
    top = (cfg.wall_joints + 1) * cfg.segment_length
    return Box(-0.45, cfg.wall_max_x + 0.15, 0.0, top + 0.1)


def frame_geometry(cfg: WorldConfig) -> dict[str, float | list[float]]:
    """What every drawing of a game (the page, ``/replay``) takes from the simulator's own
    definitions: the box shown, the floor's top and the gap's exit (m: a ball centred above
    it is out, :func:`anc_cli.sim.game.exit_height`), the sizes and the control tick."""
    box = view_box(cfg)
    return {"box": [box.x0, box.x1, box.y0, box.y1], "floor": FLOOR_Y,
            "exit_height": exit_height(cfg), "ball_radius": cfg.ball_radius,
            "segment_width": cfg.segment_width, "segment_length": cfg.segment_length,
            "dt": cfg.control_dt}


def segment_ends(poses: np.ndarray, length: float) -> np.ndarray:
    """Axis end points of segments at ``poses`` (k, 3: centre x, y and angle), shape (k, 2, 2).

    A segment's axis is vertical at angle 0; its ends are the centre -/+ length/2 along it."""
    poses = np.asarray(poses, dtype=float)
    half = 0.5 * length * np.stack([-np.sin(poses[:, 2]), np.cos(poses[:, 2])], axis=1)
    centre = poses[:, :2]
    return np.stack([centre - half, centre + half], axis=1)


def scene_of(robot_poses: np.ndarray, wall_poses: np.ndarray, ball: np.ndarray, time: float,
             cfg: WorldConfig) -> Scene:
    """A scene from segment poses (k, 3) and the ball centre (2,)."""
    return Scene(segment_ends(robot_poses, cfg.segment_length),
                 segment_ends(wall_poses, cfg.segment_length), np.asarray(ball, dtype=float),
                 cfg.ball_radius, cfg.segment_width, float(time))


def world_scene(world: World) -> Scene:
    """The scene of a live world now."""
    return scene_of(world.robot_poses(), world.wall_poses(), world.ball_position(), world.time,
                    world.cfg)


def scene_at(arrays: dict[str, np.ndarray], t: int, cfg: WorldConfig) -> Scene:
    """The scene of tick ``t`` of a trajectory artefact's datasets."""
    return scene_of(arrays["robot/poses"][t], arrays["wall/poses"][t],
                    arrays["ball/position"][t], arrays["time"][t], cfg)


def trajectory_scenes(arrays: dict[str, np.ndarray], cfg: WorldConfig,
                      every: int = 1) -> Iterator[Scene]:
    """Scenes of a trajectory artefact's ticks 0, every, 2 * every, ..."""
    for t in range(0, len(arrays["time"]), max(1, every)):
        yield scene_at(arrays, t, cfg)
