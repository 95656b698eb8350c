"""Keeping a PointNav run trained by minutes: its checkpoints judged on validation maps only, the best one its
``model.pt``, the kept folder judged once on the held-out set, and the curve drawn."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION
from navga3c.experiments.pointnav import POINTNAV, episode_pictures, keep_run, pooled
from navga3c.experiments.studies import CHECKPOINT_CURVE, HeldOut
from navga3c.ga3c.checkpoint import load_checkpoint
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C


def test_keep_run_chooses_on_validation_and_judges_the_kept_run_once(tmp_path: Path):
    run = tmp_path / "run"
    config = TrainConfig(model="d2", task="pointnav", map="procedural", random_start=True, frames=400,
                         image_size=32, agents=1, robots_per_agent=4, max_steps=60, checkpoint_every=0.5,
                         keep_checkpoints=2)  # fmt: skip
    GA3C(config, run).run()
    checkpoints = sorted((run / "checkpoints").glob("ckpt-*.pt"))
    assert len(checkpoints) >= 2
    small = replace(POINTNAV, validation=HeldOut({VALIDATION: 2}, 60, file="val.json"),
                    held_out=HeldOut({PROCEDURAL: 2}, 60, file="test.json"))  # fmt: skip
    figure = tmp_path / "figures" / "curve.png"
    kept = keep_run(run, checkpoints, tmp_path / "kept", figure, small)
    assert kept == tmp_path / "kept" / "d2-s0"
    curve = json.loads((kept / CHECKPOINT_CURVE).read_text())
    assert [row["checkpoint"] for row in curve] == [c.name for c in checkpoints], "every checkpoint, by frames"
    best = max(curve, key=lambda row: (row["spl"], -row["collisions_per_km"]))
    chosen = load_checkpoint(run / "checkpoints" / best["checkpoint"])
    kept_weights = load_checkpoint(kept / "model.pt")["model"]
    assert all((kept_weights[k] == v).all() for k, v in chosen["model"].items()), "the best one's weights"
    assert json.loads((kept / "trained.json").read_text())["frames"] == chosen["frames"]
    choice = json.loads((kept / "kept.json").read_text())
    assert choice["checkpoint"] == best["checkpoint"] and set(choice["validation_spl"]) == {"sampled", "greedy"}
    judged = "test-greedy.json" if choice["greedy"] else "test.json"
    assert set(json.loads((kept / judged).read_text())) == {PROCEDURAL}, "judged once, as chosen on validation"
    assert not (kept / ("test.json" if choice["greedy"] else "test-greedy.json")).exists()
    assert not (kept / "checkpoints").exists() and figure.stat().st_size > 10_000
    pictures = episode_pictures(kept, small, PROCEDURAL, 2, tmp_path / "episodes.png")
    sheet = np.asarray(Image.open(pictures))
    assert sheet.shape[1] > 600 and (sheet[40:300, 20:300] != 255).any(), "two top-down views drawn"
    with pytest.raises(ValueError, match="no checkpoints to choose from"):
        keep_run(run, [], tmp_path / "kept", figure, small)


def test_pooled_metrics_weigh_families_by_episodes_and_collisions_by_kilometres():
    a = {"episodes": 50, "success_rate": 1.0, "spl": 0.9, "soft_spl": 0.8, "mean_steps": 300, "mean_path_m": 6.0,
         "collision_rate": 0.0}  # fmt: skip
    b = {"episodes": 25, "success_rate": 0.4, "spl": 0.3, "soft_spl": 0.5, "mean_steps": 600, "mean_path_m": 4.0,
         "collision_rate": 0.2}  # fmt: skip
    all_ = pooled({"procedural": a, "maze": b})
    assert all_["episodes"] == 75 and all_["success_rate"] == pytest.approx(0.8) and all_["spl"] == pytest.approx(0.7)
    assert all_["mean_steps"] == pytest.approx(400) and all_["soft_spl"] == pytest.approx(0.7)
    assert all_["collisions_per_km"] == pytest.approx(5 / ((300 + 100) / 1000)), "5 collisions over 0.4 km"
