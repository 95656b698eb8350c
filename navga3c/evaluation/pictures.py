"""The paper's Fig. 4 as one picture per step: camera, map with true and predicted position, the position
heat map (16 × 16), and the true and predicted 4 × 16 depth labels (:func:`prediction_frame` of a
:class:`~navga3c.evaluation.policies.StepView`); and videos of them (:class:`VideoSink`), written as they come.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from matplotlib import colormaps
from PIL import Image, ImageDraw

from navga3c.envs.signals import DEPTH_CLASSES, DEPTH_COLS, DEPTH_ROWS, POSITION_GRID
from navga3c.evaluation.policies import StepView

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


def prediction_frame(view: StepView, model: str = "") -> np.ndarray:
    """One RGB frame: [camera | map | position heat map] over [true depth | predicted depth] and a caption
    (``model``, the step, the path so far). Its sides are multiples of 16, as video codecs want."""
    depth_width = DEPTH_CELL * DEPTH_COLS
    frame = Image.new("RGB", (816, 416), BACKGROUND)
    draw = ImageDraw.Draw(frame)
    panels = [("camera", view.camera), ("map: path and predicted cell", view.topdown)]
    if view.position_probabilities is not None:
        panels.append(("position prediction (16x16)", heat_picture(view.position_probabilities, PANEL)))
    for i, (title, image) in enumerate(panels):
        x = 10 + i * (PANEL + 12)
        frame.paste(_fit(image, PANEL), (x, 18))
        draw.text((x, 4), title, fill=TEXT)
    y = PANEL + 40
    depths = [("depth label: true", view.true_depth)]
    if view.predicted_depth is not None:
        depths.append(("depth label: predicted", view.predicted_depth))
    for i, (title, label) in enumerate(depths):
        x = 10 + i * (depth_width + 20)
        draw.text((x, y - 14), title, fill=TEXT)
        frame.paste(Image.fromarray(depth_picture(label, depth_width)), (x, y))
    draw.text((10, 396), f"{model} | step {view.step} | distance {view.path_m:.2f} m", fill=TEXT)
    return np.asarray(frame)


class VideoSink:
    """Writes pictures to an MP4 (or GIF) as they come, so a long episode needs no memory."""

    def __init__(self, path: Path, fps: int = 10) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        options = {"duration": 1000 / fps, "loop": 0} if path.suffix == ".gif" else {"fps": fps}
        self.path, self._writer = path, imageio.get_writer(path, **options)

    def __call__(self, picture: np.ndarray) -> None:
        self._writer.append_data(picture)

    def close(self) -> None:
        self._writer.close()


class PredictionVideo:
    """A :class:`~navga3c.evaluation.policies.StepObserver` that writes each step's Fig. 4 picture to a video
    (the file is made at the first picture: an evaluation that fails before leaves none)."""

    def __init__(self, path: Path, model: str, fps: int = 10) -> None:
        self.path, self.model, self.fps = path, model, fps
        self._sink: VideoSink | None = None

    def __call__(self, view: StepView) -> None:
        if self._sink is None:
            self._sink = VideoSink(self.path, self.fps)
        self._sink(prediction_frame(view, self.model))

    def close(self) -> None:
        if self._sink is not None:
            self._sink.close()


class LastViews:
    """An :class:`~navga3c.evaluation.episodes.EpisodeRecorder` that keeps each episode's top-down view as it
    ended (path, robot, a collision ring; a PointNav goal and its shortest path): ``views[episode]``."""

    def __init__(self) -> None:
        self.views: dict[int, np.ndarray] = {}
        self._envs: dict[int, object] = {}

    def begin(self, episode: int, env: object, obs: dict[str, np.ndarray], info: dict[str, object]) -> None:
        self._envs[episode] = env

    def step(self, episode: int, env: object, action: int, obs: dict[str, np.ndarray], info: dict[str, object],
             predictions: dict[str, np.ndarray]) -> None:  # fmt: skip
        pass

    def end(self, episode: int) -> None:
        view = self._envs.pop(episode).unwrapped.render()  # type: ignore[attr-defined]
        if view is not None:
            self.views[episode] = view


def tiled(views: list[tuple[str, np.ndarray]], side: int = 320, columns: int = 4) -> np.ndarray:
    """Pictures with captions in rows of ``columns``, each fitted into ``side`` pixels; a row is as tall as
    its tallest picture, so that wide maps leave no empty band below them."""
    fitted = [(caption, _fit(view, side)) for caption, view in views]
    rows = [fitted[start : start + columns] for start in range(0, len(fitted), columns)]
    heights = [max(picture.height for _, picture in row) + 28 for row in rows]
    sheet = Image.new("RGB", (columns * (side + 10) + 10, sum(heights) + 10 * len(rows) + 10), BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    y = 10
    for row, height in zip(rows, heights, strict=True):
        for column, (caption, picture) in enumerate(row):
            x = 10 + column * (side + 10)
            draw.text((x, y), caption, fill=TEXT)
            sheet.paste(picture, (x, y + 18))
        y += height + 10
    return np.asarray(sheet)
