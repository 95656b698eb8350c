"""Top-down pictures of a map with the robot, its trajectory and, optionally, a predicted position (Fig. 4a), a
PointNav goal with the shortest path to it, and a collision."""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from navga3c.envs.signals import POSITION_GRID
from navga3c.sim.maps import Map

FLOOR_RGB = (222, 218, 210)


def map_image(world: Map, pixels_per_cell: int = 12) -> np.ndarray:
    """The map as an RGB image, one block of pixels per grid cell, north at the top."""
    colours = {ch: tuple(int(255 * v) for v in rgb) for ch, rgb in world.legend.items()}
    cells = np.array([[colours.get(ch, FLOOR_RGB) for ch in row] for row in world.grid], dtype=np.uint8)
    return np.repeat(np.repeat(cells, pixels_per_cell, axis=0), pixels_per_cell, axis=1)


def draw_topdown(
    world: Map,
    base: np.ndarray,
    trajectory: list[tuple[float, float]],
    pose: tuple[float, float, float],
    robot_radius: float,
    predicted_cell: int | None = None,
    goal: tuple[float, float] | None = None,
    route: list[tuple[float, float]] | None = None,
    goal_radius: float = 0.3,
    collided: bool = False,
) -> np.ndarray:
    """``base`` (from :func:`map_image`) with the path so far, the robot and its heading drawn on it.

    ``predicted_cell`` (a position label) is outlined as a white square, as in the paper's Fig. 4a; a ``goal``
    is a green disc of ``goal_radius`` and its ``route`` (the shortest path from the start) a thin green line;
    ``collided`` marks the robot with a red ring.
    """
    scale = base.shape[1] / world.width
    image = Image.fromarray(base)
    draw = ImageDraw.Draw(image)

    def px(x: float, y: float) -> tuple[float, float]:
        return x * scale, (world.height - y) * scale

    if predicted_cell is not None:
        row, col = divmod(int(predicted_cell), POSITION_GRID)
        cw, ch = base.shape[1] / POSITION_GRID, base.shape[0] / POSITION_GRID
        draw.rectangle([col * cw, row * ch, (col + 1) * cw, (row + 1) * ch], outline=(255, 255, 255), width=2)
    if route is not None and len(route) > 1:
        draw.line([px(x, y) for x, y in route], fill=(20, 150, 60), width=1)
    if goal is not None:
        gx, gy = px(*goal)
        gr = goal_radius * scale
        draw.ellipse([gx - gr, gy - gr, gx + gr, gy + gr], outline=(20, 150, 60), width=2)
    if len(trajectory) > 1:
        draw.line([px(x, y) for x, y in trajectory], fill=(30, 90, 200), width=2)
    x, y, yaw = pose
    cx, cy = px(x, y)
    r = robot_radius * scale
    if collided:
        draw.ellipse([cx - 2.2 * r, cy - 2.2 * r, cx + 2.2 * r, cy + 2.2 * r], outline=(220, 30, 30), width=3)
    draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=(40, 40, 40))
    draw.line([(cx, cy), (cx + 1.6 * r * math.cos(yaw), cy - 1.6 * r * math.sin(yaw))], fill=(250, 250, 60), width=2)
    return np.asarray(image)
