"""The timing generator (SPEC §4): a circular shift register with left, stop, right commands.

Input: the current one-hot state (n) and a one-hot command (3: left, stop, right); output: the
next state (n). ``left`` moves the winner one place down (toward the floor, n-1 wraps to 0's
left), ``right`` one place up, ``stop`` keeps it. The net runs recurrently: its output is its
next input state, unthresholded, so it must stay winner-take-all on its own outputs. To make
that a stable attractor it is trained on the exact pairs and on soft copies of them (winner in
[0.8, 1], the others in [0, 0.2], for states and commands alike).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from anc_cli.brain.mlp import MLP, ProgressFn, TrainConfig, forward, init_mlp, train
from anc_cli.brain.training import Bar, Pretrained, one_hot, soft_one_hot, winner_take_all

COMMANDS = ("left", "stop", "right")
SHIFT = np.array([-1, 0, +1])  # position change per command


@dataclass(frozen=True)
class TimingRecipe:
    n: int = 16
    hidden: int = 24
    soft_copies: int = 20  # soft copies of each exact (state, command) pair
    soft_on: tuple[float, float] = (0.8, 1.0)
    soft_off: tuple[float, float] = (0.0, 0.2)
    bar_steps: int = 10_000
    train: TrainConfig = TrainConfig(max_iterations=3000)

    @property
    def sizes(self) -> list[int]:
        return [self.n + len(COMMANDS), self.hidden, self.n]

    def to_dict(self) -> dict:
        values = dataclasses.asdict(self)
        values["train"] = self.train.to_dict()
        values.update(sizes=self.sizes, commands=list(COMMANDS),
                      target="next state of a circular shift register: left -1, stop 0, right +1")
        return values


def shift(positions: np.ndarray, commands: np.ndarray, n: int) -> np.ndarray:
    """The exact register: next positions for command indices (0 left, 1 stop, 2 right)."""
    return (np.asarray(positions) + SHIFT[np.asarray(commands)]) % n


def step(net: MLP, state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """One recurrent step: the next state (n,) from the state (n,) and command (3,) vectors."""
    return forward(net, np.concatenate([state, command]))


def dataset(recipe: TimingRecipe, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (samples, n + 3) and targets (samples, n): exact pairs, then soft copies."""
    n = recipe.n
    positions, commands = np.meshgrid(np.arange(n), np.arange(3), indexing="ij")
    positions, commands = positions.ravel(), commands.ravel()
    exact = np.hstack([one_hot(positions, n), one_hot(commands, 3)])
    targets = one_hot(shift(positions, commands, n), n)
    reps = recipe.soft_copies
    soft_pos, soft_cmd = np.tile(positions, reps), np.tile(commands, reps)
    soft = np.hstack([
        soft_one_hot(soft_pos, n, rng, recipe.soft_on, recipe.soft_off),
        soft_one_hot(soft_cmd, 3, rng, recipe.soft_on, recipe.soft_off),
    ])
    return np.vstack([exact, soft]), np.vstack([targets, np.tile(targets, (reps, 1))])


def run_register(net: MLP, commands: np.ndarray, start: int, n: int) -> np.ndarray:
    """Run the net recurrently from one-hot ``start`` for each command index; outputs (T, n)."""
    state = one_hot([start], n)[0]
    command_rows = one_hot(commands, 3)
    outputs = np.empty((len(commands), n))
    for t, command in enumerate(command_rows):
        state = step(net, state, command)
        outputs[t] = state
    return outputs


def measure(net: MLP, recipe: TimingRecipe, rng: np.random.Generator) -> list[Bar]:
    """The bar: ``bar_steps`` random commands, recurrent, against the exact register."""
    n, steps = recipe.n, recipe.bar_steps
    commands = rng.integers(3, size=steps)
    start = int(rng.integers(n))
    outputs = run_register(net, commands, start, n)
    exact = (start + np.cumsum(SHIFT[commands])) % n
    agree = np.argmax(outputs, axis=1) == exact
    clean = winner_take_all(outputs)
    first_slip = int(np.argmin(agree & clean)) if not (agree & clean).all() else steps
    return [
        Bar("steps equal to the shift register", float(agree.mean()), 1.0, unit=""),
        Bar("steps winner-take-all", float(clean.mean()), 1.0),
        Bar("steps before the first slip", float(first_slip), float(steps)),
    ]


def pretrain(recipe: TimingRecipe, rng: np.random.Generator,
             progress: ProgressFn | None = None) -> Pretrained:
    """Make the training set, train, and measure the bar on a fresh command sequence."""
    x, target = dataset(recipe, rng)
    result = train(init_mlp(recipe.sizes, rng), x, target, recipe.train, progress)
    bars = measure(result.net, recipe, rng)
    outputs = forward(result.net, x)
    figures = {"train_max_abs_error": float(np.max(np.abs(outputs - target))),
               "train_samples": int(len(x)), "iterations": result.iterations}
    return Pretrained("timing", result.net, result.loss, recipe.to_dict(), bars, figures)
