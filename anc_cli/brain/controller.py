"""The autonomous neural controller (ANC, SPEC §5, paper Figure 9).

Per control tick, :meth:`NeuralController.act`:

1. reads the 48 sensors s; the presence detector gives p = BP(s), the position predictor
   q = PP(s) (16);
2. ticks the 5-flop with the constant-1 line on neuron 1 (``default_weight``) and p on neuron 3
   (``ball_weight``, or the chromosome's initiator gene if it has one); its latched state
   picks the behaviour: state 1 the default mode (every u = 0.5, straight and safe), state 3
   the wave, states 2, 4, 5 hold the current posture;
   two extensions add inputs to neuron 3: the summed touch above an evolved threshold
   (``touch_gene``) and whether the latched state is the wave (``latch_weight``);
3. ticks the 3-flop with drive ``position_gain * (q @ W3)``; its latched state is the command
   left / stop / right;
4. at the end of each 3-flop cycle (every ``timing_period`` ticks), in state 3, steps the timing
   generator by that command;
5. in state 3 the muscles take the wave generator's output for the timing state.

Both n-flops cycle every tick whatever the stimulus ("burning energy"). Before the 5-flop's
first cycle ends the robot is straight. Every tick's numbers are kept, and :attr:`last` gives
them as a :class:`ControllerTick` when a recorder asks (an evaluation never does, and builds
none). The neuron noise comes from the Generator passed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from anc_cli.brain import timing
from anc_cli.brain.genome import INITIATOR, TOUCH, GeneLayout
from anc_cli.brain.mlp import MLP, forward
from anc_cli.brain.nflop import NFlop, NFlopConfig, NoiseStream
from anc_cli.config import ControllerConfig, WorldConfig

if TYPE_CHECKING:  # the controller only reads a world it is handed: no pymunk here
    from anc_cli.sim.world import World

NETS = ("timing", "wave", "position", "presence")  # the pretrained nets, in pretraining order
DEFAULT, WAVE = 0, 2  # 5-flop states 1 and 3, 0-based
MODULES = ("presence", "position", "flop5", "flop3", "timing", "wave")
INTRINSIC = ("flop5", "flop3", "timing")  # active with no stimulus
STIMULUS = ("presence", "position")  # driven by the sensors


@dataclass(frozen=True)
class Brain:
    """The four pretrained nets (read by :func:`anc_cli.store.weights.load_brain`)."""

    timing: MLP
    wave: MLP
    position: MLP
    presence: MLP


@dataclass(frozen=True)
class Sensed:
    """One tick's sensing (:meth:`NeuralController.sense`): the presence p, the position
    predictor's q ((n,)) and the summed touch readings (0 where the wiring has no touch
    gene, which reads none)."""

    presence: float
    position: np.ndarray
    touch: float


@dataclass(frozen=True)
class ControllerTick:
    """Everything the controller computed in one tick."""

    presence: float
    position: np.ndarray  # (n,) q
    flop5: np.ndarray  # (5,) outputs
    flop3: np.ndarray  # (3,) outputs
    behaviour: int  # latched 5-flop state, 0-based (-1 before the first cycle)
    command: int  # latched 3-flop state: 0 left, 1 stop, 2 right (-1 before the first)
    timing: np.ndarray  # (n,) timing generator state
    wave: np.ndarray  # (n,) wave generator outputs for that state
    outputs: np.ndarray  # (n,) muscle commands u sent this tick
    activity: dict  # module -> sum of its neurons' outputs

    @property
    def timing_position(self) -> int:
        return int(np.argmax(self.timing))


class NeuralController:
    """The ANC for one episode; build a new one (with a fresh Generator) for every episode."""

    name = "anc"

    def __init__(self, brain: Brain, genes: np.ndarray, world_cfg: WorldConfig,
                 cfg: ControllerConfig, rng: np.random.Generator) -> None:
        n = world_cfg.n_joints
        layout = GeneLayout.for_robot(n, brain.wave.sizes[1], cfg.initiator_gene,
                                      cfg.touch_gene)
        blocks = layout.unravel(genes)
        ball_weight = (initiator_weight(blocks[INITIATOR]) if cfg.initiator_gene
                       else cfg.ball_weight)
        self.brain, self.cfg = brain, cfg
        self.wave_net = MLP([blocks["wave_w0"], *brain.wave.weights[1:]], list(brain.wave.biases))
        weights = _flop5_weights(cfg.default_weight, ball_weight)
        if cfg.touch_gene:  # a third input, the summed touch, and a bias from the constant 1
            weights = _with_wave_input(weights, cfg.touch_gain)
            weights[0, WAVE] = -cfg.touch_gain * float(blocks[TOUCH].item())
        if cfg.latch_weight:  # a last input: whether the latched state is the wave
            weights = _with_wave_input(weights, cfg.latch_weight)
        self.flop5 = NFlop(_flop(5, cfg.flop_period), weights)
        self.flop3 = NFlop(_flop(3, cfg.timing_period), cfg.position_gain * blocks["w3"])
        # both n-flops draw from the one stream, the 5-flop's kicks first each tick; fetched
        # in blocks, they are the numbers a draw a tick would give (NoiseStream)
        self.noise = NoiseStream(rng, self.flop5.cfg.kick_scale)
        self.timing_state = np.eye(n)[0]
        self.wave = forward(self.wave_net, self.timing_state)  # changes only with the timing
        self.outputs = np.full(n, 0.5)
        self._straight = np.full(n, 0.5)
        self._seen: tuple | None = None  # this tick's p, q, n-flop outputs, timing, wave

    def act(self, world: World) -> np.ndarray:
        """This tick's muscle commands u, (n,), from the world's sensors."""
        return self.decide(self.sense(world))

    def sense(self, world: World) -> Sensed:
        """Step 1: what the pretrained nets make of the sensors. It depends on the world
        alone, not on the chromosome: every controller in this world senses the same."""
        sensors = world.sensors()
        touch = float(sensors.sum()) if self.cfg.touch_gene else 0.0
        return Sensed(float(forward(self.brain.presence, sensors)[0]),
                      forward(self.brain.position, sensors), touch)

    def decide(self, sensed: Sensed) -> np.ndarray:
        """Steps 2-5: the tick's muscle commands u, (n,), from what was sensed (the array
        returned is never changed in place afterwards)."""
        p, q = sensed.presence, sensed.position
        five, three = self.flop5, self.flop3
        inputs = [1.0, p, sensed.touch] if self.cfg.touch_gene else [1.0, p]
        if self.cfg.latch_weight:
            inputs.append(1.0 if five.state == WAVE else 0.0)
        five.advance(np.array(inputs), self.noise)
        three.advance(q, self.noise)
        if five.state == WAVE and three.cycle_end and three.state >= 0:
            command = np.eye(3)[three.state]
            self.timing_state = timing.step(self.brain.timing, self.timing_state, command)
            self.wave = forward(self.wave_net, self.timing_state)
        if five.state == WAVE:
            self.outputs = self.wave
        elif five.state in (DEFAULT, -1):
            self.outputs = self._straight
        # references only (every one is replaced, never changed in place): no copies here
        self._seen = (p, q, five.values, three.values, five.state, three.state,
                      self.timing_state, self.wave, self.outputs)
        return self.outputs

    @property
    def last(self) -> ControllerTick | None:
        """Everything the controller computed in the last tick (None before the first)."""
        if self._seen is None:
            return None
        p, q, five, three, behaviour, command, timing_state, wave, outputs = self._seen
        five, three = np.array(five), np.array(three)
        activity = {"presence": p, "position": float(q.sum()), "flop5": float(five.sum()),
                    "flop3": float(three.sum()), "timing": float(timing_state.sum()),
                    "wave": float(wave.sum())}
        return ControllerTick(p, q, five, three, behaviour, command, timing_state, wave,
                              outputs, activity)


def _flop(n: int, period: int) -> NFlopConfig:
    return NFlopConfig(n=n, period=period, high_ticks=max(1, period // 3))


def initiator_weight(gene: np.ndarray | float) -> float:
    """The 5-flop's ball weight coded by the initiator gene (one value: the (1, 1) block, or a
    193-gene chromosome's last gene): its magnitude.

    SPEC §5 makes the weight from p positive. Read as a magnitude, a gene pushed past 0 is
    reflected back (the usual way an evolution strategy keeps a gene in bounds) instead of
    wandering among negative weights that all mean "never": at 0 the touching ball is left to
    the default mode and its spontaneous cycles."""
    return abs(float(np.asarray(gene).item()))


def _flop5_weights(default_weight: float, ball_weight: float) -> np.ndarray:
    """Inputs (constant 1, presence p) -> the 5 neurons."""
    weights = np.zeros((2, 5))
    weights[0, DEFAULT] = default_weight
    weights[1, WAVE] = ball_weight
    return weights


def _with_wave_input(weights: np.ndarray, weight: float) -> np.ndarray:
    """``weights`` (inputs, 5) with one more input, weighted ``weight`` into neuron 3 (the
    wave) alone. With the summed touch as that input and ``-gain * threshold`` from the
    constant 1, neuron 3 gains ``gain * (sum(s) - threshold)``."""
    row = np.zeros((1, 5))
    row[0, WAVE] = weight
    return np.vstack([weights, row])
