"""``anc/CoconutDance-v0``: the robot's side of the coconut dance as a Gymnasium env.

The human is a trace played back open loop, as in every replay and evaluation; the agent gives
the robot's muscle commands. One ``step`` is one tick of the tick loop every game of anc plays
(:class:`anc_cli.sim.episode.Episode`): the human's keys, the release, the agent's commands u,
one control tick of the world. So a policy that gives the evolved controller's commands plays
its ``anc replay`` game, to the bit.

- **observation** (float32, 80 numbers for 16 joints): the 48 touch sensors (0 .. 1, bottom to
  top, three a segment), the 16 measured joint angles (rad, positive toward the human's wall,
  the joint at the floor first) and their angular velocities (rad/s), after the tick;
- **action** (float32, ``Box(0, 1, (n_joints,))``): the muscle commands u (0.5 straight);
- **reward**: the ball's rise over the tick, m (0 while it is held): an episode's return is
  h_f - h_i, its final height less its release height;
- **terminated** once the game is won or lost, **truncated** at the trace's end;
- **info**: ``outcome`` ("won", "lost" or ""), ``tick``, ``ball_height_m``, ``released``.

``trace`` is a trace file, a folder of traces (a set: each ``reset`` picks a partner from the
env's ``np_random``) or a bot kind, ``"low"`` or ``"high"`` (each ``reset`` records a fresh bot
of that kind, its seed drawn from ``np_random``, for ``bot_seconds``, in ``world``: a
WorldConfig or a TOML file as ``anc``'s ``--world`` reads; a trace plays in its own world).
``render_mode``:
``"rgb_array"`` (the GIF's frame drawer, an (H, W, 3) uint8 array) or ``"ansi"`` (the Braille
picture of ``anc replay --view``, as text).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from anc_cli.config import WorldConfig
from anc_cli.sim.bots import BOTS, record_bot
from anc_cli.sim.episode import Episode
from anc_cli.sim.game import EpisodeResult
from anc_cli.sim.trace import Trace, TracePlayer
from anc_cli.sim.world import World
from anc_cli.stages.partners import trace_set
from anc_cli.store.trace import read_trace
from anc_cli.store.world import world_from
from anc_cli.view.canvas import draw_scene, plain_text
from anc_cli.view.gif import draw_frame
from anc_cli.view.scene import view_box, world_scene

SENSORS_PER_SEGMENT = 3
MAX_BOT_SEED = 2**31 - 1


class _Commands:
    """The agent's side of the tick loop: the commands the current ``step`` was given."""

    name = "agent"

    def __init__(self, n_joints: int) -> None:
        self.u = np.full(n_joints, 0.5)

    def act(self, world: World) -> np.ndarray:
        return self.u


class CoconutDanceEnv(gym.Env):
    """The coconut dance, the robot's side (the module says what each part holds)."""

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 60}

    def __init__(self, trace: str | Path = "low", render_mode: str | None = None,
                 world: WorldConfig | str | Path | None = None,
                 bot_seconds: float = 20.0) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: give one of "
                             f"{self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self._bot = str(trace) if str(trace) in BOTS else None
        self._traces = [] if self._bot else _traces_of(Path(trace))
        if isinstance(world, str | Path):
            world = world_from(Path(world))  # a TOML file, as anc's --world
        if world is not None and self._traces and self._traces[0].world != world:
            raise ValueError(f"trace {trace}: recorded in another world than the one given "
                             f"(a trace plays only in its own)")
        self.world_config = world or (self._traces[0].world if self._traces else WorldConfig())
        self.bot_seconds = bot_seconds
        n = self.world_config.n_joints
        sensors = SENSORS_PER_SEGMENT * n
        low = np.concatenate([np.zeros(sensors), np.full(2 * n, -np.inf)]).astype(np.float32)
        high = np.concatenate([np.ones(sensors), np.full(2 * n, np.inf)]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(0.0, 1.0, (n,), dtype=np.float32)
        self.world: World | None = None
        self.trace: Trace | None = None
        self._episode: Episode | None = None
        self._commands = _Commands(n)
        self._height = 0.0

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.trace = self._partner()
        self.world = World(self.trace.world, self.trace.ball_start)
        self._episode = Episode(self.world, TracePlayer(self.trace), self._commands)
        self._height = self.world.ball_height()
        return self._observation(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._episode is None or self.world is None or self.trace is None:
            raise RuntimeError("call reset() before step()")
        self._commands.u = np.clip(np.asarray(action, dtype=float), 0.0, 1.0)
        self._episode.step()
        height = self.world.ball_height()
        reward, self._height = height - self._height, height
        terminated = self.world.outcome is not None
        truncated = not terminated and self.world.tick >= self.trace.ticks
        return self._observation(), float(reward), terminated, truncated, self._info()

    def result(self) -> EpisodeResult:
        """How the game stands (its end, once over): outcome, rise, fitness (SPEC §6)."""
        if self._episode is None:
            raise RuntimeError("call reset() first")
        return self._episode.result()

    def render(self) -> np.ndarray | str | None:
        if self.render_mode is None or self.world is None:
            return None
        scene, box = world_scene(self.world), view_box(self.world.cfg)
        if self.render_mode == "ansi":
            return plain_text(draw_scene(scene, box))
        return np.asarray(draw_frame(scene, box), dtype=np.uint8)

    def _partner(self) -> Trace:
        if self._bot is not None:
            seed = int(self.np_random.integers(0, MAX_BOT_SEED))
            return record_bot(self._bot, self.world_config, seed, self.bot_seconds)[0]
        if len(self._traces) == 1:
            return self._traces[0]
        return self._traces[int(self.np_random.integers(len(self._traces)))]

    def _observation(self) -> np.ndarray:
        world = self.world
        return np.concatenate([world.sensors(), world.joint_angles(),
                               world.joint_velocities()]).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        world = self.world
        return {"outcome": world.outcome or "", "tick": world.tick,
                "ball_height_m": world.ball_height(), "released": world.released}


def _traces_of(path: Path) -> list[Trace]:
    """A trace file's trace, or a folder's traces in name order, as ``anc``'s ``--trace``
    names them (:func:`anc_cli.stages.partners.trace_set`); ValueError for neither."""
    if not path.exists():
        raise ValueError(f"trace {str(path)!r}: neither a trace file, a folder of traces nor "
                         f"a bot kind ({', '.join(sorted(BOTS))})")
    traces = [read_trace(f) for f in trace_set([path])]
    if any(t.world != traces[0].world for t in traces[1:]):
        raise ValueError(f"{path}: its traces were recorded in different worlds")
    return traces
