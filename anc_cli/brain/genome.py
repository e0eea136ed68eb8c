"""The chromosome's named gene layout (SPEC §5): W3 (16 x 3) then the wave generator's
input-to-hidden weights (16 x 9), 192 genes for a 16-joint robot.

Gene names say where each gene goes: ``w3[j,c]`` weights position output j into 3-flop neuron c
(0 left, 1 stop, 2 right); ``wave_w0[p,h]`` weights timing position p into wave hidden unit h.

An extension, off unless asked for (``ControllerConfig.initiator_gene``): a 193rd gene,
``flop5_ball[0,0]``, the weight of the ball's presence p into the 5-flop's neuron 3, the one
that starts the wave. Under SPEC's 192 genes that weight is fixed, and while the ball touches
the body the share of cycles state 3 wins is the same for every chromosome.

Another (``ControllerConfig.touch_gene``): ``flop5_touch[0,0]``, the threshold of the summed
touch readings above which they drive neuron 3 (``touch_gain * (sum(s) - threshold)``). A ball
pinned beside the body and one the wall presses into it read differently in sum, and p, which
saturates, does not tell them apart: with it the wave can wait for the release. It comes
before the initiator gene, which stays the chromosome's last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INITIATOR = "flop5_ball"  # an optional block: presence p -> 5-flop neuron 3
TOUCH = "flop5_touch"  # an optional block: the summed touch's threshold into 5-flop neuron 3
BLOCKS = ("w3", "wave_w0", TOUCH, INITIATOR)  # every block a layout may hold, in layout order


@dataclass(frozen=True)
class Block:
    """One named matrix of genes."""

    name: str
    shape: tuple[int, int]

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass(frozen=True)
class GeneLayout:
    """The blocks of a chromosome, in order; ravel and unravel between vector and matrices."""

    blocks: tuple[Block, ...]

    @classmethod
    def for_robot(cls, n_joints: int = 16, wave_hidden: int = 9,
                  initiator_gene: bool = False, touch_gene: bool = False) -> GeneLayout:
        """SPEC's layout; with ``touch_gene`` the touch threshold and with ``initiator_gene``
        the 5-flop's ball weight are appended."""
        blocks = [Block("w3", (n_joints, 3)), Block("wave_w0", (n_joints, wave_hidden))]
        if touch_gene:
            blocks.append(Block(TOUCH, (1, 1)))
        if initiator_gene:
            blocks.append(Block(INITIATOR, (1, 1)))
        return cls(tuple(blocks))

    @property
    def size(self) -> int:
        return sum(block.size for block in self.blocks)

    def names(self) -> list[str]:
        """One name per gene, e.g. ``w3[4,2]``."""
        return [f"{b.name}[{i},{j}]" for b in self.blocks
                for i in range(b.shape[0]) for j in range(b.shape[1])]

    def ravel(self, matrices: dict[str, np.ndarray]) -> np.ndarray:
        """The chromosome (size,) from one matrix per block."""
        return np.concatenate([np.asarray(matrices[b.name], dtype=float).reshape(b.size)
                               for b in self.blocks])

    def unravel(self, genes: np.ndarray) -> dict[str, np.ndarray]:
        """One (copied) matrix per block from a chromosome; ValueError on a wrong length."""
        genes = np.asarray(genes, dtype=float)
        if genes.shape != (self.size,):
            raise ValueError(f"a chromosome of this layout has {self.size} genes, "
                             f"got shape {genes.shape}")
        matrices, at = {}, 0
        for block in self.blocks:
            matrices[block.name] = genes[at:at + block.size].reshape(block.shape).copy()
            at += block.size
        return matrices

    def to_dict(self) -> dict:
        return {"blocks": [{"name": b.name, "shape": list(b.shape)} for b in self.blocks],
                "size": self.size}

    @classmethod
    def from_dict(cls, values: dict) -> GeneLayout:
        """The inverse of :meth:`to_dict`, as an artefact stores it; ValueError when it is not
        a layout this version knows (unknown blocks, bad shapes, a size that does not add up)."""
        blocks = []
        for entry in values["blocks"]:
            name, shape = str(entry["name"]), tuple(int(k) for k in entry["shape"])
            if name not in BLOCKS or len(shape) != 2 or min(shape) < 1:
                raise ValueError(f"unknown gene block {name!r} of shape {list(shape)}")
            blocks.append(Block(name, shape))  # type: ignore[arg-type]
        layout, names = cls(tuple(blocks)), [b.name for b in blocks]
        if names[:2] != ["w3", "wave_w0"] or names != [n for n in BLOCKS if n in names]:
            raise ValueError(f"gene blocks {names} are not w3, wave_w0 and optional {TOUCH} "
                             f"and {INITIATOR}")
        if "size" in values and int(values["size"]) != layout.size:
            raise ValueError(f"gene blocks add up to {layout.size}, not {values['size']}")
        return layout

    def has(self, name: str) -> bool:
        return any(block.name == name for block in self.blocks)


def initial_chromosome(layout: GeneLayout, wave_w0: np.ndarray, rng: np.random.Generator,
                       ball_weight: float | None = None,
                       touch_threshold: float | None = None) -> np.ndarray:
    """SPEC §6: W3 uniform in [-0.5, 0.5], the wave genes as pretrained; the initiator gene,
    if the layout has one, at the fixed controller's ``ball_weight``, and the touch gene at
    ``touch_threshold``."""
    w3 = layout.blocks[0]
    matrices = {"w3": rng.uniform(-0.5, 0.5, size=w3.shape), "wave_w0": wave_w0}
    if layout.has(TOUCH):
        if touch_threshold is None:
            raise ValueError("a layout with the touch gene needs its starting threshold")
        matrices[TOUCH] = np.full((1, 1), touch_threshold)
    if layout.has(INITIATOR):
        if ball_weight is None:
            raise ValueError("a layout with the initiator gene needs its starting ball_weight")
        matrices[INITIATOR] = np.full((1, 1), ball_weight)
    return layout.ravel(matrices)
