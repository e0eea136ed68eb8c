"""The wave generator (SPEC §4): 16 one-hot timing positions -> 9 hidden -> 16 muscle outputs.

The chosen wave form is the bump of :mod:`anc_cli.sim.waveform`, the one the wall's bulge and the
``wave`` baseline use: for timing position p, a bump of ``wave_joints`` (8) joints whose lowest
joint is p, defined by the segments' lean (a triangle that rises to 2 alpha toward the partner
and falls back), so that the joint targets come in blocks of +alpha, -alpha, +alpha (outputs
u = 1, 0, 1) and sum to zero, and the body above the bump stands straight (u = 0.5). Position 0
is the bump entering at the floor; positions past 16 - 8 show it running off the top. When the
timing generator steps right, the bump climbs one joint.

Its input-to-hidden weights (16 x 9 = 144) are 144 of the chromosome's 192 genes (SPEC §5):
evolution starts from the ones trained here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from anc_cli.brain.mlp import ProgressFn, TrainConfig, forward, init_mlp, train
from anc_cli.brain.training import Bar, Pretrained
from anc_cli.config import WorldConfig
from anc_cli.sim.waveform import wave_table

# The target as every wave artefact's config names it: the function's path in the release that
# made the golden weights (it is anc_cli.sim.waveform.wave_table now). The text is part of the
# stored recipe, which the golden test compares, so it keeps its first spelling.
WAVE_TARGET = "anc_cli.waveform.wave_table(n, wave_joints)"
WAVE_FORM = ("lean-triangle bump of waveform.bump: position p's lowest joint is p; joint targets "
             "in blocks of +alpha, -alpha, +alpha (u = 1, 0, 1), u = 0.5 elsewhere")


@dataclass(frozen=True)
class WaveRecipe:
    n: int = 16
    hidden: int = 9
    wave_joints: float = 8.0  # bump length, joints
    restarts: int = 4  # random initialisations; the best fit is kept
    max_abs_error: float = 0.05  # the bar
    train: TrainConfig = TrainConfig(max_iterations=4000, weight_decay=1e-6)

    @classmethod
    def for_world(cls, cfg: WorldConfig) -> WaveRecipe:
        return cls(n=cfg.n_joints, wave_joints=cfg.wave_joints)

    @property
    def sizes(self) -> list[int]:
        return [self.n, self.hidden, self.n]

    def to_dict(self) -> dict:
        values = dataclasses.asdict(self)
        values["train"] = self.train.to_dict()
        values.update(sizes=self.sizes, wave_form=WAVE_FORM,
                      target=WAVE_TARGET)
        return values


def dataset(recipe: WaveRecipe) -> tuple[np.ndarray, np.ndarray]:
    """Inputs: the n one-hot positions (n, n); targets: the wave table's outputs (n, n)."""
    return np.eye(recipe.n), wave_table(recipe.n, recipe.wave_joints)


def pretrain(recipe: WaveRecipe, rng: np.random.Generator,
             progress: ProgressFn | None = None) -> Pretrained:
    """Train from ``restarts`` seeded starts, keep the one with the smallest worst error."""
    x, target = dataset(recipe)
    best, best_error, errors = None, np.inf, []
    for restart in range(recipe.restarts):
        result = train(init_mlp(recipe.sizes, rng), x, target, recipe.train,
                       _over_restarts(progress, restart, recipe.restarts))
        error = float(np.max(np.abs(forward(result.net, x) - target)))
        errors.append(error)
        if error < best_error:
            best, best_error = result, error
    mean_error = float(np.mean(np.abs(forward(best.net, x) - target)))
    bars = [Bar("max abs error over all positions and outputs", best_error,
                recipe.max_abs_error, at_least=False)]
    figures = {"mean_abs_error": mean_error, "restart_max_errors": errors,
               "iterations": best.iterations}
    return Pretrained("wave", best.net, best.loss, recipe.to_dict(), bars, figures)


def _over_restarts(progress: ProgressFn | None, restart: int, restarts: int) -> ProgressFn | None:
    """Report one restart's iterations as part of the count over all restarts."""
    if progress is None:
        return None
    return lambda done, total, loss: progress(restart * total + done, restarts * total, loss)
