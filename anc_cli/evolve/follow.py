"""A mutant checked against its parent's replay: the replay's game, where it is that game.

With the parent replayed beside its mutants (``compare="mean"`` or ``"paired"``), each of a
generation's mutants plays with the replay's own noise stream. The world moves by the muscle
commands and the human's keys alone, so a mutant whose commands are the replay's at every tick
plays the very game the replay played: the same ticks, rise and bending, the same score.
Beside a still parent nearly every mutant is such a one (docs/sweeps.md: 20 of 20 mutants of
a still high robot played its replay's game), and each was a whole game of physics.

So the replay is played with a :class:`Recording` of what its controller sensed each tick
(the pretrained nets read the world alone, not the chromosome:
:meth:`~anc_cli.brain.controller.NeuralController.sense`) and the commands it sent, and a
mutant is first *followed* along it (:func:`follow`): its controller decides each tick from the
replay's sensing, and while its commands equal the replay's to the bit, its world is the
replay's world, by induction from the first tick. A mutant that agrees to the replay's end
played the replay's game, and its evaluation is the replay's under its own index; one that
differs at some tick is played as it always was, from its start. Exact: every evaluation is the
one its own game gives, on any workers. A watch (``on_tick``) sees the followed ticks as it
would see them played (the tick, whether the ball is released, the commands), so a race within
the game stops a followed mutant where it would have stopped it played.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from anc_cli.brain.controller import NeuralController, Sensed
from anc_cli.evolve.climber import Candidate
from anc_cli.evolve.fitness import Evaluation, Problem, make_controller, play_scored
from anc_cli.sim.episode import OnTick
from anc_cli.sim.wall import HumanAction


@dataclass
class Recording:
    """One game as its controller saw and played it, tick by tick (tick k's step leaves the
    world at tick k + 1): what it sensed, the commands u it sent ((n,) each) and the human's
    keys; the tick the ball was released at (None: never), the game's noise stream and
    partner, and its evaluation (set once the game has ended)."""

    noise: int
    partner: int
    sensed: list[Sensed] = field(default_factory=list)
    commands: list[np.ndarray] = field(default_factory=list)
    keys: list[HumanAction] = field(default_factory=list)
    release_tick: int | None = None
    evaluation: Evaluation | None = None


class _Recorder:
    """A controller that plays as the one it wraps and keeps what it sensed and sent."""

    def __init__(self, controller: NeuralController, recording: Recording) -> None:
        self.controller, self.recording = controller, recording
        self.name = controller.name

    def act(self, world) -> np.ndarray:
        sensed = self.controller.sense(world)
        commands = self.controller.decide(sensed)
        self.recording.sensed.append(sensed)
        self.recording.commands.append(commands)  # (never changed in place: no copy)
        return commands

    def after(self, world, action: HumanAction) -> None:
        """After the tick's step: the keys played, and the release."""
        self.recording.keys.append(action)
        self.recording.release_tick = world.release_tick


def record_game(problem: Problem, candidate: Candidate, partner: int = 0,
                on_tick: OnTick | None = None) -> Recording:
    """``candidate``'s game with ``partner`` under its noise (as
    :func:`anc_cli.evolve.worker.play_candidate` plays it), recorded; its evaluation, under the
    candidate's index, is the recording's."""
    recording = Recording(candidate.noise, partner)
    recorder = _Recorder(make_controller(problem, candidate.genes, candidate.noise,
                                         partner=partner), recording)

    def watched(world, outputs, action) -> None:
        recorder.after(world, action)
        if on_tick is not None:
            on_tick(world, outputs, action)

    game = play_scored(problem.traces[partner], recorder, candidate.noise, watched)
    recording.evaluation = dataclasses.replace(game, index=candidate.index)
    return recording


@dataclass
class _FollowedWorld:
    """What a watch reads of a followed tick's world: its tick after the step, and the
    release (a ball released at tick t is free from the step that ends at t + 1)."""

    tick: int
    released_at: int | None

    @property
    def released(self) -> bool:
        return self.released_at is not None and self.tick > self.released_at

    @property
    def release_tick(self) -> int | None:
        return self.released_at if self.released else None


def follow(problem: Problem, candidate: Candidate, recording: Recording,
           on_tick: OnTick | None = None) -> Evaluation | None:
    """``candidate``'s evaluation if its game is the recorded one (its commands the recorded
    commands at every tick), else None: it must be played. ``on_tick`` watches each followed
    tick as it would watch the tick played, and may raise to stop the game as it would."""
    if candidate.noise != recording.noise or recording.evaluation is None:
        raise ValueError(f"mutant {candidate.index} (noise {candidate.noise}) cannot follow "
                         f"a game with noise {recording.noise}"
                         + ("" if recording.evaluation else " that has not ended"))
    controller = make_controller(problem, candidate.genes, candidate.noise,
                                 partner=recording.partner)
    world = _FollowedWorld(0, recording.release_tick)
    for tick, (sensed, commands, keys) in enumerate(
            zip(recording.sensed, recording.commands, recording.keys, strict=True), start=1):
        if not np.array_equal(controller.decide(sensed), commands):
            return None
        if on_tick is not None:
            world.tick = tick
            on_tick(world, commands, keys)
    return dataclasses.replace(recording.evaluation, index=candidate.index)
