"""Checkpoints: atomic, the last K kept, a damaged newest one skipped on resume, the episode log rewound to
the checkpoint, a new run refused where one has trained, clear errors."""

import csv
import json
from pathlib import Path

import pytest
import torch

from navga3c.ga3c.checkpoint import CheckpointError, Checkpoints, load_checkpoint
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.server import GA3C, TrainingError
from navga3c.ga3c.stats import EPISODE_FIELDS

SMALL = {"image_size": 32, "agents": 2, "robots_per_agent": 2, "unroll": 10}


def test_missing_or_corrupt_checkpoint_gives_a_clear_error(tmp_path: Path):
    with pytest.raises(CheckpointError, match="no checkpoint in"):
        GA3C(TrainConfig(**SMALL), tmp_path / "empty", resume=True)
    broken = tmp_path / "ckpt-000000000001.pt"
    broken.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot be read as a checkpoint"):
        load_checkpoint(broken)
    other = tmp_path / "other" / "checkpoints"
    other.mkdir(parents=True)
    Checkpoints(other, 3).save({"model": {"w": torch.ones(2)}}, 5)
    with pytest.raises(CheckpointError, match="its weights do not fit this network"):
        GA3C(TrainConfig(**SMALL), tmp_path / "other", resume=True)


def test_resume_skips_a_damaged_newest_checkpoint_and_says_so(tmp_path: Path):
    run = tmp_path / "run"
    first = GA3C(TrainConfig(**SMALL), run)
    first.save_checkpoint()
    first.stats.frames = 500
    newest = first.save_checkpoint()
    first.link.close()
    newest.write_bytes(newest.read_bytes()[:100])  # cut short, as by a full disk
    resumed = GA3C(TrainConfig(**SMALL), run, resume=True)
    assert resumed.stats.frames == 0, "the older checkpoint"
    assert len(resumed.skipped_checkpoints) == 1 and newest.name in resumed.skipped_checkpoints[0]
    resumed.link.close()


def test_resume_drops_the_episodes_logged_after_its_checkpoint(tmp_path: Path):
    run = tmp_path / "run"
    first = GA3C(TrainConfig(**SMALL), run)
    first.stats.frames = 500
    first.save_checkpoint()
    first.link.close()
    rows = [EPISODE_FIELDS, *([i, frames, 1.0, 0, 0.5] + [0] * (len(EPISODE_FIELDS) - 5) for i, frames in
                              enumerate((200, 500, 800, 1100), 1))]  # fmt: skip
    with RunFolder(run).episodes.open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    resumed = GA3C(TrainConfig(**SMALL), run, resume=True)
    resumed.link.close()
    assert resumed.dropped_episodes == 2
    assert [r["frames"] for r in RunFolder(run).episode_rows()] == ["200", "500"], "the log ends at the checkpoint"


def test_each_sitting_is_recorded_with_the_config_fields_it_changed(tmp_path: Path):
    folder = RunFolder(tmp_path)
    assert folder.record_sitting(TrainConfig(**SMALL).model_dump(), 0, 0.0)["changed"] == {}, "the first sitting"
    TrainConfig(**SMALL).save(folder.config)
    curriculum = TrainConfig(**{**SMALL, "map": "procedural:all"})
    entry = folder.record_sitting(curriculum.model_dump(), 500, 60.0)
    assert entry["sitting"] == 2 and entry["changed"] == {"map": ["corridor", "procedural:all"]}
    assert [s["frames"] for s in json.loads(folder.sittings.read_text())] == [0, 500]


def test_checkpoints_are_atomic_and_the_last_k_are_kept(tmp_path: Path):
    checkpoints = Checkpoints(tmp_path, keep=2)
    for frames in (10, 20, 30):
        checkpoints.save({"frames": frames, "w": torch.ones(3)}, frames)
    assert [p.name for p in checkpoints.paths()] == ["ckpt-000000000020.pt", "ckpt-000000000030.pt"]
    assert not list(tmp_path.glob("*.tmp"))
    assert load_checkpoint(checkpoints.latest())["frames"] == 30


def test_a_new_run_is_refused_in_a_folder_where_a_run_has_trained_and_nothing_of_it_changes(tmp_path: Path):
    run = tmp_path / "run"
    first = GA3C(TrainConfig(**SMALL), run)
    first.stats.frames = 500
    checkpoint = first.save_checkpoint()
    first.link.close()
    before = checkpoint.read_bytes()
    with pytest.raises(TrainingError, match=rf"{run} holds a run already \(ckpt-000000000500.pt\): resume it"):
        GA3C(TrainConfig(**SMALL), run)
    assert RunFolder(run).checkpoints().paths() == [checkpoint] and checkpoint.read_bytes() == before
    assert not RunFolder(run).episodes.exists() and not RunFolder(run).sittings.exists()
    started = RunFolder(tmp_path / "stopped-before-training")
    started.path.mkdir()
    TrainConfig(**SMALL).save(started.config)
    GA3C(TrainConfig(**SMALL), started.path).link.close()  # a config alone: nothing trained there, a fresh run
