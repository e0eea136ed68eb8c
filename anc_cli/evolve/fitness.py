"""What one evaluation plays and how it is scored (SPEC §6).

An evaluation replays the whole trace from t = 0 with one chromosome and one indexed noise
stream, through the world's tick loop (:func:`anc_cli.sim.episode.play_trace`); its
:class:`Evaluation` keeps the outcome, the rise and the bending, and :meth:`Evaluation.score`
is what selection compares.

Against several partners (a problem of several traces) an evaluation is one game per trace,
each with its own noise stream (:func:`anc_cli.seeding.run_stream`'s ``partner``), and
:func:`pooled` makes their :class:`Evaluation` s one: its score is the mean (or, with
``EvolveConfig.pool_score``, the worst or the lower quartile) of the games' scores. Each game
is a task of its own (:func:`evaluate_game`), so a pool of workers plays one mutant's games
side by side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from anc_cli.brain.controller import Brain, NeuralController
from anc_cli.config import ControllerConfig
from anc_cli.evolve.config import POOL_SCORES, EvolveConfig
from anc_cli.seeding import run_stream
from anc_cli.sim.episode import Controller, OnTick, play_trace
from anc_cli.sim.game import WON, EpisodeResult, exit_height
from anc_cli.sim.trace import Trace

MAX_BEND = 0.5  # the most wave activity a robot can have: every |u - 0.5| at its limit


@dataclass(frozen=True)
class Problem:
    """Everything an evaluation needs (sent once to each worker): the partners' traces (one
    world config), the nets, the wiring and the run's seed."""

    traces: tuple[Trace, ...]
    brain: Brain
    controller: ControllerConfig
    seed: int

    def __post_init__(self) -> None:
        if not self.traces:
            raise ValueError("a problem needs at least one trace")
        if any(t.world != self.traces[0].world for t in self.traces[1:]):
            raise ValueError("the traces were recorded in different world configs")

    @property
    def trace(self) -> Trace:
        """The first partner's trace (its world is every partner's)."""
        return self.traces[0]

    @property
    def partners(self) -> int:
        return len(self.traces)


@dataclass(frozen=True)
class Evaluation:
    """The outcome of playing one chromosome on the trace."""

    index: int
    fitness: float  # SPEC §6: the rise if positive, else 0 (m)
    outcome: str | None
    ticks: int
    rise: float  # h_f - h_i, m, unclipped (negative when the ball sank or dropped)
    wave_activity: float = 0.0  # mean |u - 0.5| from the release on (0: straight)
    bending_saved_s: float = 0.0  # bend-seconds not spent (see score), s
    bend_allowed_s: float = 0.0  # the most bend-seconds the trace allows after the release
    # (MAX_BEND over all its time after the release), s
    played_s: float = 0.0  # the game's time from the release to its end, s (0: no release)
    exit_rise: float | None = None  # the gap's exit minus h_i, m (game.exit_height)
    games: tuple[Evaluation, ...] = ()  # against several partners: each game (pooled)
    raced_out: bool = False  # its games so far showed it cannot be kept (evolve.race): they
    # are all it played, and it scores below every bar

    def score(self, cfg: EvolveConfig) -> float:
        """What selection compares, m: the rise (or the fitness) to ``cfg.resolution``; a won
        game's height, with ``win_height="exit"``, is the gap's exit, and it gains
        ``cfg.effort_cost`` for each bend-second it did not spend.

        A held ball's height differs by micrometres from one mutant (and one noise draw) to
        the next; compared to the last bit, those differences would pass for progress, and a
        parent that held the ball a hair higher by luck would block every neutral mutant.

        The game is judged once a tick, so a won ball's centre is up to one tick of flight
        above the exit: 5.5 cm at 3.3 m/s. Measured there, a flick out of the gap outscores
        a robot that stood straight while the human lifted. "exit" scores every win at the
        exit itself, above every game still in play.

        The effort saving ranks the wins by the bending they did not spend, as Gymnasium's
        ``ctrl_cost_weight`` prices a robot's actions: ``effort_cost`` m per bend-second
        saved. A game bends mean |u - 0.5| (at most ``MAX_BEND``) each tick from the release
        to its end; it saves what it did not bend of the most the trace allows (``MAX_BEND``
        over all the trace's time after the release). So a win saves by bending less and by
        winning sooner. Without it a wave that neither helps nor spoils the lift is neutral
        and drifts. Games not won gain nothing: until the ball is out the game is to lift it
        at all, and a price on bending there taxed the search for the lift (docs/experiments.md,
        "Where the experiments stand"). The gain is compared to ``cfg.effort_resolution`` (by
        default not rounded: of two wins, saving a little more is a little better). Beside
        eight partners a gain of a tenth of a millimetre a game, bought by a wave a few
        per cent smaller, fitted the eight and lost partners never met (docs/partners.md,
        "The plateau, and the price fitted to eight"): to the resolution, such a mutant ties
        its parent.

        With ``cfg.effort_basis="rate"`` the saving is what the game's mean |u - 0.5| leaves
        of ``MAX_BEND``, over all the trace's time after the release: a win saves by bending
        less each second and nothing by ending sooner, so a robot that lifts the ball out
        fast while waving no longer scores as one that waits still for its partner's lift.
        Either saving is at most the most the trace allows less what the game has bent so
        far (the race's ceiling, :mod:`anc_cli.evolve.race`, holds for both).

        ``cfg.effort_clock`` prices the game's own time as well: a win also spends that many
        bend-seconds each second from the release to its end, whatever it bends. Beside the
        rate it rewards the quick lift again (at its rate a slow win by luck outranks a sure
        fast one) while a robot that waits still for its partner's lift still outranks one
        that waves it out sooner, as long as the clock costs less than the wave saves
        (docs/sweeps.md). It only takes away, so the race's ceilings still hold, and the
        race within a game takes the price of the time a game has played so far off its
        ceiling (:class:`anc_cli.evolve.race.GameCeiling`): beside a quick parent a slow
        game stops sooner.

        A pooled evaluation scores its games' scores by ``cfg.pool_score``; a raced-out one,
        -inf."""
        if self.raced_out:
            return -math.inf
        if self.games:
            return pool_score([game.score(cfg) for game in self.games], cfg.pool_score)
        height = self.rise if cfg.selection == "rise" else self.fitness
        won = self.outcome == WON
        if won and cfg.win_height == "exit" and self.exit_rise is not None:
            height = self.exit_rise
        height = to_resolution(height, cfg.resolution)
        if not won:
            return height
        return height + to_resolution(cfg.effort_cost * self.effort_saved_s(cfg),
                                      cfg.effort_resolution)

    def effort_saved_s(self, cfg: EvolveConfig) -> float:
        """The bend-seconds this game saved on ``cfg.effort_basis``, less
        ``cfg.effort_clock`` for each second it played after the release, s (see
        :meth:`score`)."""
        if cfg.effort_basis == "rate":
            saved = self.bend_allowed_s * (1.0 - self.wave_activity / MAX_BEND)
        else:
            saved = self.bending_saved_s
        if cfg.effort_clock:
            saved -= cfg.effort_clock * self.played_s
        return saved


def to_resolution(height: float, resolution: float) -> float:
    """``height`` (m) to the nearest multiple of ``resolution`` (0: as it is), as selection
    compares it."""
    if resolution > 0.0:
        return math.floor(height / resolution + 0.5) * resolution
    return height


def make_controller(problem: Problem, genes: np.ndarray, index: int,
                    noise: str = "noise", partner: int = 0) -> NeuralController:
    """The controller of evaluation ``index``'s game with ``partner``: this chromosome, that
    game's noise (or, with ``noise="fresh"``, fresh draw ``index``'s)."""
    return NeuralController(problem.brain, genes, problem.trace.world, problem.controller,
                            run_stream(problem.seed, noise, index, partner))


def evaluate(problem: Problem, genes: np.ndarray, index: int,
             on_tick: OnTick | None = None) -> Evaluation:
    """Replay every partner's trace from t = 0 with this chromosome and evaluation ``index``'s
    noise (``on_tick`` watches every tick; it may raise to abandon the game): one game, or
    the games pooled."""
    return pooled([evaluate_game(problem, genes, index, k, on_tick)
                   for k in range(problem.partners)])


def evaluate_game(problem: Problem, genes: np.ndarray, index: int, partner: int = 0,
                  on_tick: OnTick | None = None) -> Evaluation:
    """Evaluation ``index``'s game with partner ``partner`` alone."""
    controller = make_controller(problem, genes, index, partner=partner)
    return play_scored(problem.traces[partner], controller, index, on_tick)


def evaluate_fresh(problem: Problem, genes: np.ndarray, draw: int) -> Evaluation:
    """Replay with fresh noise ``draw`` (0, 1, ...), from a stream no evaluation of the run
    uses: how a chromosome does when its luck is not the one it was selected with, every
    partner's game pooled. The result's index is ``-1 - draw``."""
    return pooled([play_scored(trace, make_controller(problem, genes, draw, "fresh", k), -1 - draw)
                   for k, trace in enumerate(problem.traces)])


def pool_score(scores: list[float], how: str) -> float:
    """The score of a set of games: the ``mean`` of theirs, the worst (``min``), or the lower
    quartile (``q25``, numpy's linear interpolation)."""
    if how == "mean":
        return float(np.mean(scores))
    if how == "min":
        return float(min(scores))
    if how == "q25":
        return float(np.quantile(scores, 0.25))
    raise ValueError(f"pool score must be one of {POOL_SCORES}, got {how!r}")


def pooled(games: list[Evaluation]) -> Evaluation:
    """One evaluation of a set of games of one chromosome (a single game is itself): the
    means of fitness, rise and wave activity; won when every game was won, lost when every
    one was lost; the games kept for the score."""
    if len(games) == 1:
        return games[0]
    outcomes = {game.outcome for game in games}
    return Evaluation(index=games[0].index, fitness=float(np.mean([g.fitness for g in games])),
                      outcome=outcomes.pop() if len(outcomes) == 1 else None,
                      ticks=sum(g.ticks for g in games),
                      rise=float(np.mean([g.rise for g in games])),
                      wave_activity=float(np.mean([g.wave_activity for g in games])),
                      games=tuple(games))


def raced_out(games: list[Evaluation]) -> Evaluation:
    """A mutant raced out after ``games`` (:mod:`anc_cli.evolve.race`): those games, no
    fitness or rise of its own (NaN), and a score below every bar."""
    return Evaluation(index=games[0].index, fitness=math.nan, outcome=None,
                      ticks=sum(g.ticks for g in games), rise=math.nan, games=tuple(games),
                      raced_out=True)


def bend_allowed(trace: Trace, release_tick: int | None) -> float:
    """The most bend-seconds a game on ``trace`` released at ``release_tick`` can spend, s:
    ``MAX_BEND`` over the trace's time after the release (0 with no release). The race's
    ceilings and the scores take it from here alike (:mod:`anc_cli.evolve.race`)."""
    if release_tick is None:
        return 0.0
    return MAX_BEND * max(0, trace.ticks - release_tick) * trace.world.control_dt


def played_after_release(trace: Trace, result: EpisodeResult) -> float:
    """A game's time from the release to its end, s (0 with no release)."""
    if result.release_tick is None:
        return 0.0
    return (result.ticks - result.release_tick) * trace.world.control_dt


def bending_saved(trace: Trace, result: EpisodeResult) -> float:
    """Bend-seconds a game did not spend, s: ``MAX_BEND`` over the trace's time after the
    release, less its mean |u - 0.5| over its own ticks after the release times their time."""
    if result.release_tick is None:
        return 0.0
    spent = result.wave_activity * (result.ticks - result.release_tick) * trace.world.control_dt
    return bend_allowed(trace, result.release_tick) - spent


def play_scored(trace: Trace, controller: Controller, index: int,
                on_tick: OnTick | None = None) -> Evaluation:
    """One game of ``controller`` (the neural one, or a baseline) on ``trace``, scored as
    evaluation ``index``."""
    result = play_trace(trace, controller, on_tick)
    return Evaluation(index=index, fitness=result.fitness, outcome=result.outcome,
                      ticks=result.ticks, rise=result.rise, wave_activity=result.wave_activity,
                      bending_saved_s=bending_saved(trace, result),
                      bend_allowed_s=bend_allowed(trace, result.release_tick),
                      played_s=played_after_release(trace, result),
                      exit_rise=exit_height(trace.world) - result.release_height)
