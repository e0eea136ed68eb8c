"""Scripted humans that play from what they see and feel (SPEC §7).

Both bots move the wall in until it squeezes the ball (the foot pushed back into its groove by a
chosen depth), wait for the wall to settle, and release the ball. Then ``low`` holds still, a
passive wall; ``high`` keeps rolling bulges up the wall to lift the ball, moving in again
whenever the squeeze slackens. Each bot's seed draws its reaction time, squeeze depth, settling
time and the ball's release height, so traces of different seeds differ.

Habits come in three spreads. ``narrow`` is the first release's (the shipped ``traces/*.h5``);
``wide`` spans what people did when they played by hand in the terminal (squeezes of 1-6 cm,
waits of 0.3-3 s before the release, releases from tick 140 to 370) and, for ``high``, a
delay before the first bulge and the bend key held and let go in turn (the bulge relaxes while
it is up): the partners of ``traces/low/``. ``busy`` is ``wide`` with a busy person's bulges
(the key held 1.5-3 s, let go at most 0.2 s, so the ball does not fall back between them): the
partners who lift the ball themselves, as the paper's busy human did, of ``traces/high/``. The
two draw the same numbers in the same order, so a seed's ``busy`` bot is its ``wide`` one
but for the bulges (and ``low`` makes no bulges: its ``busy`` and ``wide`` bots are one).
"""

from __future__ import annotations

import math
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


BULGE_TIMING = {"wide": ((0.5, 3.0), (0.0, 0.8)),  # (hold, pause) ranges, s
                "busy": ((1.5, 3.0), (0.0, 0.2))}
SPREADS = ("narrow", *BULGE_TIMING)


@dataclass(frozen=True)
class BotHabits:
    """A bot's personal numbers, drawn from its seed. Times in s, lengths in m."""

    reaction_s: float  # before the first key
    squeeze_m: float  # foot push-back at which the ball counts as trapped
    settle_s: float  # wait after trapping before releasing
    release_height: float  # ball centre height, m
    bulge_delay_s: float = 0.0  # (high) wait after the release before the first bulge
    bulge_hold_s: float = math.inf  # (high) the bend key held this long, then let go ...
    bulge_pause_s: float = 0.0  # ... for this long (the bulge relaxes), and so on

    @classmethod
    def draw(cls, rng: np.random.Generator, cfg: WorldConfig,
             spread: str = "narrow") -> BotHabits:
        """Draw from the ``narrow`` ranges (the first release's, in its order of draws), the
        ``wide`` ones or the ``busy`` ones."""
        if spread == "narrow":
            return cls(reaction_s=float(rng.uniform(0.2, 1.0)),
                       squeeze_m=float(rng.uniform(0.025, 0.04)),
                       settle_s=float(rng.uniform(0.8, 1.5)),
                       release_height=float(cfg.release_height + rng.uniform(-0.05, 0.05)))
        if spread not in BULGE_TIMING:
            raise ValueError(f"habits must be one of {SPREADS}, got {spread!r}")
        hold, pause = BULGE_TIMING[spread]
        return cls(reaction_s=float(rng.uniform(0.2, 2.0)),
                   squeeze_m=float(rng.uniform(0.012, 0.06)),
                   settle_s=float(rng.uniform(0.3, 3.0)),
                   release_height=float(cfg.release_height + rng.uniform(-0.08, 0.08)),
                   bulge_delay_s=float(rng.uniform(0.0, 1.5)),
                   bulge_hold_s=float(rng.uniform(*hold)),
                   bulge_pause_s=float(rng.uniform(*pause)))


class Bot:
    """Trap the ball, release it, then ``after_release`` decides."""

    name = "bot"

    def __init__(self, cfg: WorldConfig, rng: np.random.Generator,
                 spread: str = "narrow") -> None:
        self.cfg = cfg
        self.habits = BotHabits.draw(rng, cfg, spread)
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
        move = TOWARD if slack else STILL
        return HumanAction(move=move, bend=+1 if self._bending(world) else 0)

    def _bending(self, world: World) -> bool:
        """Whether the bend key is down: after the delay, held and let go in turn."""
        habits = self.habits
        since = (world.tick - (world.release_tick or 0)) * self.cfg.control_dt
        if since < habits.bulge_delay_s:
            return False
        if math.isinf(habits.bulge_hold_s):
            return True
        phase = (since - habits.bulge_delay_s) % (habits.bulge_hold_s + habits.bulge_pause_s)
        return phase < habits.bulge_hold_s


BOTS = {"low": LowBot, "high": HighBot}


def record_bot(name: str, cfg: WorldConfig, seed: int, seconds: float,
               controller: Controller | None = None,
               spread: str = "narrow") -> tuple[Trace, EpisodeResult]:
    """Let bot ``name`` with habits of ``spread`` play for ``seconds`` beside ``controller``
    (default: straight).

    Returns the trace of the keys it pressed and how its own game went. The game is played to
    the end of the time, whatever happens, so the trace has its full length.
    """
    bot = BOTS[name](cfg, bot_stream(seed), spread)
    world = World(cfg, bot.ball_start())
    ticks = int(round(seconds / cfg.control_dt))
    keys = np.zeros((ticks, 2), dtype=np.int8)

    def log(world: World, outputs: np.ndarray, action: HumanAction) -> None:
        keys[world.tick - 1] = (action.move, action.bend)

    result = run_episode(world, bot, controller or Straight(cfg), ticks, stop_at_outcome=False,
                         on_tick=log)
    trace = Trace(move=keys[:, 0].copy(), bend=keys[:, 1].copy(),
                  release_tick=result.release_tick, ball_start=world.ball_start,
                  producer=f"bot:{name}" + ("" if spread == "narrow" else f":{spread}"),
                  world=cfg)
    return trace, result
