"""``navga3c experiment fig4``: the paper's Fig. 4 for a trained run — the position prediction as a
16 × 16 heat map beside the true position on the map, and the predicted against the true 4 × 16 depth —
as PNGs at a few steps of an episode and as a video of the whole episode.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from navga3c.ga3c.evaluate import VideoSink, evaluate


def fig4(run_dir: Path, out_dir: Path, steps: tuple[int, ...] = (50, 300, 900), seed: int = 777) -> list[Path]:
    """Drive one episode of ``run_dir``'s policy; write ``<run>-step<N>.png`` and ``<run>.mp4`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob(f"{run_dir.name}-step*.png"):  # an earlier episode's steps: not this one's
        old.unlink()
    video = VideoSink(out_dir / f"{run_dir.name}.mp4")
    written: list[Path] = []

    def sink(step: int, picture: np.ndarray) -> None:
        video(step, picture)
        if step in steps:
            path = out_dir / f"{run_dir.name}-step{step}.png"
            Image.fromarray(picture).save(path)
            written.append(path)

    try:
        evaluate(run_dir, episodes=1, seed=seed, frame_sink=sink, write=False)
    finally:
        video.close()
    return [*written, video.path]
