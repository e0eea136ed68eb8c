"""A scene drawn in Braille characters for the terminal (no rich here: the CLI colours it).

Each character cell holds 2 x 4 dots, and a terminal cell is about twice as tall as wide, so a
dot is about square: ``rows`` lines of ``cols`` characters show a box ``2 cols`` dots wide and
``4 rows`` dots tall. Every dot remembers which layer drew it; a cell takes the highest layer
among its dots, so the ball stays visible in front of the chains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anc_cli.view.scene import Box, Scene

EMPTY, FLOOR, WALL, ROBOT, BALL = range(5)  # layers, lowest first
LAYER_NAMES = ("empty", "floor", "wall", "robot", "ball")
_BRAILLE = 0x2800
# bit of the dot at (row, column) inside a cell (the Unicode Braille pattern order)
_DOT_BITS = np.array([[0x01, 0x08], [0x02, 0x10], [0x04, 0x20], [0x40, 0x80]], dtype=np.int64)


@dataclass(frozen=True)
class Cell:
    char: str
    layer: int


class BrailleCanvas:
    """A grid of ``rows`` x ``cols`` character cells over the world box ``box``."""

    def __init__(self, box: Box, cols: int, rows: int) -> None:
        self.box, self.cols, self.rows = box, cols, rows
        self.dots = np.zeros((4 * rows, 2 * cols), dtype=np.int8)  # layer per dot, row 0 on top

    def _to_dots(self, points: np.ndarray) -> np.ndarray:
        """World points (k, 2), m -> dot (row, col) as floats."""
        points = np.asarray(points, dtype=float)
        col = (points[:, 0] - self.box.x0) / self.box.width * self.dots.shape[1]
        row = (self.box.y1 - points[:, 1]) / self.box.height * self.dots.shape[0]
        return np.stack([row, col], axis=1)

    def _plot(self, dots: np.ndarray, layer: int) -> None:
        index = np.floor(dots).astype(int)
        inside = ((index[:, 0] >= 0) & (index[:, 0] < self.dots.shape[0])
                  & (index[:, 1] >= 0) & (index[:, 1] < self.dots.shape[1]))
        rows, cols = index[inside, 0], index[inside, 1]
        self.dots[rows, cols] = np.maximum(self.dots[rows, cols], layer)

    def line(self, a: np.ndarray, b: np.ndarray, layer: int) -> None:
        """A straight line from world point ``a`` to ``b``."""
        ends = self._to_dots(np.array([a, b]))
        steps = int(np.ceil(np.max(np.abs(ends[1] - ends[0])))) + 1
        t = np.linspace(0.0, 1.0, steps + 1)[:, None]
        self._plot(ends[0] + t * (ends[1] - ends[0]), layer)

    def circle(self, centre: np.ndarray, radius: float, layer: int) -> None:
        """A circle's outline of ``radius`` m around world point ``centre``."""
        angles = np.linspace(0.0, 2.0 * np.pi, 96, endpoint=False)
        ring = np.asarray(centre) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        self._plot(self._to_dots(ring), layer)

    def cells(self) -> list[list[Cell]]:
        """The picture as ``rows`` lists of ``cols`` cells, top line first."""
        blocks = self.dots.reshape(self.rows, 4, self.cols, 2).transpose(0, 2, 1, 3)
        bits = np.where(blocks > 0, _DOT_BITS, 0).sum(axis=(2, 3))
        layers = blocks.max(axis=(2, 3))
        return [[Cell(chr(_BRAILLE + int(bits[r, c])) if bits[r, c] else " ", int(layers[r, c]))
                 for c in range(self.cols)] for r in range(self.rows)]


def draw_scene(scene: Scene, box: Box, cols: int = 60, rows: int = 30) -> list[list[Cell]]:
    """The scene in ``rows`` lines of ``cols`` Braille cells."""
    canvas = BrailleCanvas(box, cols, rows)
    canvas.line(np.array([box.x0, 0.003]), np.array([box.x1, 0.003]), FLOOR)
    for layer, segments in ((WALL, scene.wall), (ROBOT, scene.robot)):
        for a, b in segments:
            canvas.line(a, b, layer)
    canvas.circle(scene.ball, scene.ball_radius, BALL)
    return canvas.cells()


def plain_text(cells: list[list[Cell]]) -> str:
    """The picture as plain text lines (for logs and tests)."""
    return "\n".join("".join(cell.char for cell in row) for row in cells)
