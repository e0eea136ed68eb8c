"""A replay as an animated GIF, drawn with Pillow (no display needed).

Pillow draws each frame directly (thick lines for the capsule segments, a disc for the ball):
about a millisecond a frame, where a matplotlib figure per frame would take tens.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from PIL import Image, ImageDraw

from anc_cli.atomic import atomic_path
from anc_cli.view.scene import Box, Scene

BACKGROUND = (250, 250, 247)
COLOURS = {"floor": (90, 90, 90), "wall": (70, 110, 200), "robot": (200, 80, 40),
           "ball": (120, 80, 30), "text": (30, 30, 30)}


def draw_frame(scene: Scene, box: Box, pixels_per_m: float = 200.0) -> Image.Image:
    """One frame of ``scene`` (an RGB image, ``box`` at ``pixels_per_m``), time at the top."""
    size = (round(box.width * pixels_per_m), round(box.height * pixels_per_m))
    image = Image.new("RGB", size, BACKGROUND)
    draw = ImageDraw.Draw(image)

    def px(x: float, y: float) -> tuple[float, float]:
        return ((x - box.x0) * pixels_per_m, (box.y1 - y) * pixels_per_m)

    draw.line([px(box.x0, 0.0), px(box.x1, 0.0)], fill=COLOURS["floor"], width=3)
    width = max(1, round(scene.segment_width * pixels_per_m))
    for name, segments in (("wall", scene.wall), ("robot", scene.robot)):
        for a, b in segments:
            draw.line([px(*a), px(*b)], fill=COLOURS[name], width=width, joint="curve")
    x, y = scene.ball
    r = scene.ball_radius
    draw.ellipse([px(x - r, y + r), px(x + r, y - r)], fill=COLOURS["ball"])
    draw.text((6, 4), f"t = {scene.time:5.2f} s", fill=COLOURS["text"])
    return image


def write_gif(path: os.PathLike | str, scenes: Iterable[Scene], box: Box,
              frame_seconds: float, pixels_per_m: float = 200.0) -> Path:
    """Write the scenes as a looping GIF, each frame shown ``frame_seconds`` (atomic write)."""
    frames = [draw_frame(scene, box, pixels_per_m) for scene in scenes]
    if not frames:
        raise ValueError("a GIF needs at least one frame")
    with atomic_path(path) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=round(1000 * frame_seconds), loop=0, optimize=False)
    return Path(path)
