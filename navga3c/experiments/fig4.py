"""``navga3c experiment fig4``: the paper's Fig. 4 for a trained run — the position prediction as a
16 × 16 heat map beside the true position on the map, and the predicted against the true 4 × 16 depth —
as PNGs at a few steps of an episode and as a video of the whole episode.
"""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from navga3c.evaluation.evaluate import evaluate
from navga3c.evaluation.pictures import VideoSink, prediction_frame
from navga3c.evaluation.policies import StepView
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder


def fig4(run_dir: Path, out_dir: Path, steps: tuple[int, ...] = (50, 300, 900), seed: int = 777) -> list[Path]:
    """Drive one episode of ``run_dir``'s policy; write ``<run>-step<N>.png`` and ``<run>.mp4`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob(f"{run_dir.name}-step*.png"):  # an earlier episode's steps: not this one's
        old.unlink()
    model = TrainConfig.load(RunFolder(run_dir).config).model
    video = VideoSink(out_dir / f"{run_dir.name}.mp4")
    written: list[Path] = []

    def show(view: StepView) -> None:
        picture = prediction_frame(view, model)
        video(picture)
        if view.step in steps:
            path = out_dir / f"{run_dir.name}-step{view.step}.png"
            Image.fromarray(picture).save(path)
            written.append(path)

    try:
        evaluate(run_dir, episodes=1, seed=seed, on_step=show, write=False)
    finally:
        video.close()
    return [*written, video.path]
