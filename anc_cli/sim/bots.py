"""Scripted humans that play from what they see and feel (SPEC §7).

Both bots move the wall in until it squeezes the ball (the foot pushed back into its groove by a
chosen depth), wait for the wall to settle, and release the ball. Then ``low`` holds still, a
passive wall; ``high`` keeps rolling bulges up the wall to lift the ball, moving in again
whenever the squeeze slackens. Each bot's seed draws its reaction time, squeeze depth, settling
time and the ball's release height, so traces of different seeds differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anc_cli.config import WorldConfig
from anc_cli.seeding import bot_stream
from anc_cli.sim.baselines import Straight
from anc_cli.sim.episode import Controller, EpisodeResult, run_episode
from anc_cli.sim.trace import Trace
from anc_cli.sim.wall import IDLE, HumanAction
from anc_cli.sim.world import World, default_ball_start

TOWARD, STILL = -1, 0


@dataclass(frozen=True)
class BotHabits:
    """A bot's personal numbers, drawn from its seed."""

    reaction_s: float  # before the first key
    squeeze_m: float  # foot push-back at which the ball counts as trapped
    settle_s: float  # wait after trapping before releasing
    release_height: float  # ball centre height, m

    @classmethod
    def draw(cls, rng: np.random.Generator, cfg: WorldConfig) -> BotHabits:
        return cls(reaction_s=float(rng.uniform(0.2, 1.0)),
                   squeeze_m=float(rng.uniform(0.025, 0.04)),
                   settle_s=float(rng.uniform(0.8, 1.5)),
                   release_height=float(cfg.release_height + rng.uniform(-0.05, 0.05)))


class Bot:
    """Trap the ball, release it, then ``after_release`` decides."""

    name = "bot"

    def __init__(self, cfg: WorldConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.habits = BotHabits.draw(rng, cfg)
        self._trapped_tick: int | None = None

    def ball_start(self) -> tuple[float, float]:
        return default_ball_start(self.cfg, self.habits.release_height)

    def act(self, world: World) -> tuple[HumanAction, bool]:
        if world.released:
            return self.after_release(world), False
        if world.time < self.habits.reaction_s:
            return IDLE, False
        if self._trapped_tick is None:
            if world.foot.compression(self.cfg) < self.habits.squeeze_m:
                return HumanAction(move=TOWARD), False
            self._trapped_tick = world.tick
        waited = (world.tick - self._trapped_tick) * self.cfg.control_dt
        return IDLE, waited >= self.habits.settle_s

    def after_release(self, world: World) -> HumanAction:
        return IDLE


class LowBot(Bot):
    """A passive wall once the ball is trapped."""

    name = "low"


class HighBot(Bot):
    """Rolls bulges up the wall for ever, keeping the ball squeezed."""

    name = "high"

    def after_release(self, world: World) -> HumanAction:
        slack = world.foot.compression(self.cfg) < 0.5 * self.habits.squeeze_m
        return HumanAction(move=TOWARD if slack else STILL, bend=+1)


BOTS = {"low": LowBot, "high": HighBot}


def record_bot(name: str, cfg: WorldConfig, seed: int, seconds: float,
               controller: Controller | None = None) -> tuple[Trace, EpisodeResult]:
    """Let bot ``name`` play for ``seconds`` beside ``controller`` (default: straight).

    Returns the trace of the keys it pressed and how its own game went. The game is played to
    the end of the time, whatever happens, so the trace has its full length.
    """
    bot = BOTS[name](cfg, bot_stream(seed))
    world = World(cfg, bot.ball_start())
    ticks = int(round(seconds / cfg.control_dt))
    keys = np.zeros((ticks, 2), dtype=np.int8)

    def log(world: World, outputs: np.ndarray, action: HumanAction) -> None:
        keys[world.tick - 1] = (action.move, action.bend)

    result = run_episode(world, bot, controller or Straight(cfg), ticks, stop_at_outcome=False,
                         on_tick=log)
    trace = Trace(move=keys[:, 0].copy(), bend=keys[:, 1].copy(),
                  release_tick=result.release_tick, ball_start=world.ball_start,
                  producer=f"bot:{name}", world=cfg)
    return trace, result
