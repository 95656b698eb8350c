"""The paper's Fig. 4 as one picture per step: camera, map with true and predicted position, the position
heat map (16 × 16), and the true and predicted 4 × 16 depth labels. Used for eval videos and figures.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from PIL import Image, ImageDraw

from navga3c.envs.signals import DEPTH_CLASSES, DEPTH_COLS, DEPTH_ROWS, POSITION_GRID

PANEL = 256  # side of the square panels in pixels
DEPTH_CELL = 22  # pixels per depth-label cell
BACKGROUND = (255, 255, 255)
TEXT = (20, 20, 20)


def depth_picture(label: np.ndarray, width: int) -> np.ndarray:
    """A 4 × 16 depth label coloured by class (viridis: near dark, far bright), ``width`` pixels wide."""
    colours = (colormaps["viridis"](np.linspace(0, 1, DEPTH_CLASSES))[:, :3] * 255).astype(np.uint8)
    cell = width // DEPTH_COLS
    picture = colours[np.asarray(label).reshape(DEPTH_ROWS, DEPTH_COLS)]
    return np.repeat(np.repeat(picture, cell, axis=0), cell, axis=1)


def heat_picture(probabilities: np.ndarray, side: int) -> np.ndarray:
    """A 16 × 16 position distribution as a grey heat map (white = likely), ``side`` pixels square."""
    grid = np.asarray(probabilities, dtype=np.float64).reshape(POSITION_GRID, POSITION_GRID)
    grid = (255 * grid / max(grid.max(), 1e-12)).astype(np.uint8)
    cell = side // POSITION_GRID
    return np.repeat(np.repeat(np.stack([grid] * 3, axis=-1), cell, axis=0), cell, axis=1)


def _fit(image: np.ndarray, side: int) -> Image.Image:
    picture = Image.fromarray(image)
    scale = side / max(picture.size)
    size = (max(1, round(picture.width * scale)), max(1, round(picture.height * scale)))
    return picture.resize(size, Image.Resampling.NEAREST)


def prediction_frame(
    camera: np.ndarray,
    topdown: np.ndarray,
    true_depth: np.ndarray,
    predicted_depth: np.ndarray | None,
    position_probabilities: np.ndarray | None,
    caption: str = "",
) -> np.ndarray:
    """One RGB frame: [camera | map | position heat map] over [true depth | predicted depth] and a caption.

    Its sides are multiples of 16, as video codecs want.
    """
    depth_width = DEPTH_CELL * DEPTH_COLS
    frame = Image.new("RGB", (816, 416), BACKGROUND)
    draw = ImageDraw.Draw(frame)
    panels = [("camera", camera), ("map: path and predicted cell", topdown)]
    if position_probabilities is not None:
        panels.append(("position prediction (16x16)", heat_picture(position_probabilities, PANEL)))
    for i, (title, image) in enumerate(panels):
        x = 10 + i * (PANEL + 12)
        frame.paste(_fit(image, PANEL), (x, 18))
        draw.text((x, 4), title, fill=TEXT)
    y = PANEL + 40
    depths = [("depth label: true", true_depth)]
    if predicted_depth is not None:
        depths.append(("depth label: predicted", predicted_depth))
    for i, (title, label) in enumerate(depths):
        x = 10 + i * (depth_width + 20)
        draw.text((x, y - 14), title, fill=TEXT)
        frame.paste(Image.fromarray(depth_picture(label, depth_width)), (x, y))
    draw.text((10, 396), caption, fill=TEXT)
    return np.asarray(frame)
