"""What pretraining a net gives back: the net, its curve, its recipe and its measured bars."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from anc_cli.brain.mlp import MLP


@dataclass(frozen=True)
class Bar:
    """One acceptance bar: ``value`` must be ``>=`` (or ``<=``) ``threshold``."""

    name: str
    value: float
    threshold: float
    at_least: bool = True  # False: value must be at most threshold
    unit: str = ""

    @property
    def met(self) -> bool:
        return self.value >= self.threshold if self.at_least else self.value <= self.threshold

    def describe(self) -> str:
        sign = ">=" if self.at_least else "<="
        return f"{self.name} {self.value:.4g}{self.unit} (bar {sign} {self.threshold:g}{self.unit})"

    def to_dict(self) -> dict[str, Any]:
        return {"value": float(self.value), "threshold": float(self.threshold),
                "at_least": self.at_least, "unit": self.unit, "met": self.met}


@dataclass
class Pretrained:
    """A pretrained net: weights, loss curve, training recipe (JSON-ready), bars and extras."""

    name: str
    net: MLP
    loss: np.ndarray
    recipe: dict[str, Any]
    bars: list[Bar]
    figures: dict[str, Any] = field(default_factory=dict)  # other measured numbers
    seconds: float = 0.0

    @property
    def met(self) -> bool:
        return all(bar.met for bar in self.bars)

    def failed(self) -> list[Bar]:
        return [bar for bar in self.bars if not bar.met]


def one_hot(indices: np.ndarray, n: int) -> np.ndarray:
    """Rows of the n x n identity, shape (len(indices), n)."""
    return np.eye(n)[np.asarray(indices, dtype=int)]


def soft_one_hot(indices: np.ndarray, n: int, rng: np.random.Generator,
                 on: tuple[float, float] = (0.9, 1.0),
                 off: tuple[float, float] = (0.0, 0.1)) -> np.ndarray:
    """One-hot rows with the winner uniform in ``on`` and the rest uniform in ``off``."""
    rows = rng.uniform(*off, size=(len(indices), n))
    rows[np.arange(len(indices)), indices] = rng.uniform(*on, size=len(indices))
    return rows


def winner_take_all(outputs: np.ndarray, high: float = 0.9, low: float = 0.1) -> np.ndarray:
    """Per row: the largest output is above ``high`` and every other below ``low``."""
    ranked = np.sort(outputs, axis=-1)
    return (ranked[..., -1] > high) & (ranked[..., -2] < low)
