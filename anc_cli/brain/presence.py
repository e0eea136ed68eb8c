"""The ball presence detector (SPEC §4): 48 sensors -> hidden -> 1 (ball touching or not).

Positives (target 1) are world contacts (:mod:`anc_cli.brain.contacts`). Negatives (target 0)
are empty patterns (all sensors 0: the ball away) and white noise: every sensor independently
uniform in [0, a], with the level a uniform in ``noise_levels`` for each pattern. A pattern
counts as "ball present" when the output is above 0.5.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from anc_cli.brain.contacts import ContactRecipe, ContactSets
from anc_cli.brain.mlp import MLP, ProgressFn, TrainConfig, forward, init_mlp, train
from anc_cli.brain.training import Bar, Pretrained

THRESHOLD = 0.5


@dataclass(frozen=True)
class PresenceRecipe:
    n_sensors: int = 48
    hidden: int = 8
    noise_per_contact: float = 1.0  # white-noise negatives per training contact
    empty_per_contact: float = 0.1  # empty negatives per training contact
    noise_levels: tuple[float, float] = (0.05, 1.0)
    held_out_noise: int = 5000  # fresh white-noise patterns for the bar
    min_accuracy: float = 0.99
    contacts: ContactRecipe = ContactRecipe()
    held_out: ContactRecipe = ContactRecipe(postures=40, episodes=4)
    train: TrainConfig = TrainConfig(max_iterations=300, weight_decay=1e-5)

    @property
    def sizes(self) -> list[int]:
        return [self.n_sensors, self.hidden, 1]

    def to_dict(self) -> dict:
        values = dataclasses.asdict(self)
        values["train"] = self.train.to_dict()
        values.update(sizes=self.sizes,
                      negatives="empty patterns and white noise U(0, a), a ~ U(noise_levels)")
        return values


def white_noise(count: int, recipe: PresenceRecipe, rng: np.random.Generator) -> np.ndarray:
    """``count`` white-noise sensor patterns (count, n_sensors)."""
    levels = rng.uniform(*recipe.noise_levels, size=(count, 1))
    return rng.uniform(0.0, 1.0, size=(count, recipe.n_sensors)) * levels


def present(net: MLP, sensors: np.ndarray) -> np.ndarray:
    """Whether the ball is detected in each pattern (N, 48) -> (N,) bool."""
    return forward(net, sensors)[..., 0] > THRESHOLD


def dataset(recipe: PresenceRecipe, contacts: ContactSets,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (N, 48) and targets (N, 1): contacts, then white noise, then empty patterns."""
    positives = contacts.train.sensors
    noise = white_noise(int(round(recipe.noise_per_contact * len(positives))), recipe, rng)
    empty = np.zeros((int(round(recipe.empty_per_contact * len(positives))), recipe.n_sensors))
    x = np.vstack([positives, noise, empty])
    target = np.concatenate([np.ones(len(positives)), np.zeros(len(noise) + len(empty))])
    return x, target[:, None]


def pretrain(recipe: PresenceRecipe, contacts: ContactSets, rng: np.random.Generator,
             progress: ProgressFn | None = None) -> Pretrained:
    """Train, then measure accuracy on held-out contacts and on fresh white noise."""
    x, target = dataset(recipe, contacts, rng)
    result = train(init_mlp(recipe.sizes, rng), x, target, recipe.train, progress)
    net = result.net
    contact_accuracy = float(np.mean(present(net, contacts.held_out.sensors)))
    noise_accuracy = float(np.mean(~present(net, white_noise(recipe.held_out_noise, recipe, rng))))
    bars = [Bar("accuracy on held-out contacts", contact_accuracy, recipe.min_accuracy),
            Bar("accuracy on fresh white noise", noise_accuracy, recipe.min_accuracy)]
    figures = {
        "held_out_contacts": int(len(contacts.held_out)),
        "held_out_noise": recipe.held_out_noise,
        "empty_pattern_output": float(forward(net, np.zeros(recipe.n_sensors))[0]),
        "train_accuracy": float(np.mean(present(net, x) == (target[:, 0] > THRESHOLD))),
        "iterations": result.iterations,
    }
    return Pretrained("presence", net, result.loss, recipe.to_dict(), bars, figures)
