"""The ball position predictor (SPEC §4): 48 sensors -> hidden -> 16 joints.

Trained on world contacts (:mod:`anc_cli.brain.contacts`). The target is soft: output j is
``exp(-(j - c)^2 / (2 sigma^2))`` with c the height of the sensors' centre of mass in joint
units, so the outputs form a bump over the touched joints. The predicted joint is the largest
output; the true joint is c rounded to the nearest joint (clipped to 0 .. n-1).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from anc_cli.brain.contacts import ContactRecipe, Contacts, ContactSets
from anc_cli.brain.mlp import MLP, ProgressFn, TrainConfig, forward, init_mlp, train
from anc_cli.brain.training import Bar, Pretrained
from anc_cli.numerics import exp


@dataclass(frozen=True)
class PositionRecipe:
    n: int = 16
    hidden: int = 24
    sigma: float = 0.75  # width of the soft target, joints
    within: int = 1  # the bar counts predictions within this many joints
    min_share: float = 0.95  # ... on at least this share of held-out contacts
    contacts: ContactRecipe = ContactRecipe()
    held_out: ContactRecipe = ContactRecipe(postures=40, episodes=4)
    train: TrainConfig = TrainConfig(max_iterations=300, weight_decay=1e-5)

    @property
    def sizes(self) -> list[int]:
        return [3 * self.n, self.hidden, self.n]

    def to_dict(self) -> dict:
        values = dataclasses.asdict(self)
        values["train"] = self.train.to_dict()
        values.update(sizes=self.sizes,
                      target="exp(-(j - c)^2 / (2 sigma^2)), c = sensors' centre of mass height "
                             "in joint units (joint j at height j)")
        return values


def true_joint(contacts: Contacts, n: int) -> np.ndarray:
    """The joint nearest the sensors' centre of mass, shape (N,)."""
    return np.clip(np.rint(contacts.centre_of_mass()), 0, n - 1).astype(int)


def soft_targets(contacts: Contacts, n: int, sigma: float) -> np.ndarray:
    """Soft one-hot targets (N, n) around the centre of mass."""
    centre = contacts.centre_of_mass()[:, None]
    return exp(-((np.arange(n)[None, :] - centre) ** 2) / (2.0 * sigma**2))


def predict(net: MLP, sensors: np.ndarray) -> np.ndarray:
    """Predicted joint for each sensor pattern (N, 48) -> (N,)."""
    return np.argmax(forward(net, sensors), axis=-1)


def joint_errors(net: MLP, contacts: Contacts, n: int) -> np.ndarray:
    """|predicted - true| joint for every contact, shape (N,)."""
    return np.abs(predict(net, contacts.sensors) - true_joint(contacts, n))


def pretrain(recipe: PositionRecipe, contacts: ContactSets, rng: np.random.Generator,
             progress: ProgressFn | None = None) -> Pretrained:
    """Train on ``contacts.train``; the bar is measured on ``contacts.held_out``."""
    data = contacts.train
    result = train(init_mlp(recipe.sizes, rng), data.sensors,
                   soft_targets(data, recipe.n, recipe.sigma), recipe.train, progress)
    held = joint_errors(result.net, contacts.held_out, recipe.n)
    share = float(np.mean(held <= recipe.within))
    bars = [Bar(f"held-out contacts within +-{recipe.within} joint", share, recipe.min_share)]
    figures = {
        "held_out_contacts": int(len(held)),
        "train_contacts": int(len(data)),
        "held_out_exact_share": float(np.mean(held == 0)),
        "held_out_mean_abs_error_joints": float(np.mean(held)),
        "train_within_share": float(np.mean(
            joint_errors(result.net, data, recipe.n) <= recipe.within)),
        "iterations": result.iterations,
    }
    for source in ("posed", "episode"):
        chosen = contacts.held_out.source == source
        if chosen.any():
            figures[f"held_out_{source}_within_share"] = float(np.mean(
                held[chosen] <= recipe.within))
    return Pretrained("position", result.net, result.loss, recipe.to_dict(), bars, figures)
