"""A new auxiliary task is one spec: registered in one place, it gets a head, a loss, rollout labels, an
evaluation metric, a logged loss and a Table I column, through a real training run."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from navga3c.evaluation.evaluate import evaluate
from navga3c.experiments.table1 import table_columns
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.server import GA3C
from navga3c.ga3c.stats import RunLog
from navga3c.model import presets
from navga3c.model.aux_tasks import AUX_TASKS, AuxTask, register_aux_task

HEADINGS = 8


def heading_label(info: dict) -> np.ndarray:
    """The robot's heading in eighths of a turn: a toy task the encoder can learn from the wall colours."""
    yaw = float(info["pose"][2]) % (2 * math.pi)
    return np.array([int(yaw / (2 * math.pi) * HEADINGS) % HEADINGS], dtype=np.int64)


HEADING = AuxTask("heading", "HD", heading_label, 1, HEADINGS, "encoder", "heading_accuracy", "heading acc")


@pytest.fixture
def heading_task(monkeypatch: pytest.MonkeyPatch) -> None:
    register_aux_task(HEADING)  # the one call
    monkeypatch.setitem(presets.PRESETS, "heading", {"heading": 2.0})  # a model that trains it
    yield
    del AUX_TASKS["heading"]


def test_a_task_registered_in_one_place_is_trained_evaluated_and_logged(heading_task: None, tmp_path: Path):
    with pytest.raises(ValueError, match="already registered"):
        register_aux_task(AuxTask("heading", "X", heading_label, 2, 3, "lstm", "x", "x"))
    run = tmp_path / "run"
    config = TrainConfig(model="heading", frames=800, image_size=32, agents=1, robots_per_agent=4, unroll=10,
                         max_steps=60, log_every=0.5, random_start=True)  # fmt: skip
    ga3c = GA3C(config, run)
    initial = {k: v.clone() for k, v in ga3c.shared.net.heading.state_dict().items()}
    assert "frame budget" in ga3c.run()
    trained = ga3c.shared.net.heading.state_dict()
    assert any(not torch.equal(initial[k], trained[k]) for k in initial), "the head was trained"
    assert {"heading_loss", "heading_accuracy"} <= set(ga3c.stats.losses)
    line = RunLog(RunFolder(tmp_path / "log"), 1, ga3c.stats).line({"fps": 0, "pps": 0, "tps": 0}, ga3c.stats.summary())
    assert "| HD " in line, "on the progress line"
    tags = EventAccumulator(str(run / "tensorboard")).Reload().Tags()["scalars"]
    assert "heading_loss" in tags, "in TensorBoard"
    metrics = evaluate(run, episodes=2, write=False)
    assert 0 <= metrics["heading_accuracy"] <= 1
    assert table_columns()["eval_heading_accuracy"] == "heading acc"
    assert presets.model_name("heading") == "NavGA3C+HD", "its name in tables and plots"


def test_a_position_task_says_how_far_off_its_guess_is_measured():
    with pytest.raises(ValueError, match="a position task, and only one, has a distance_metric"):
        AuxTask("where", "W", heading_label, 1, 64, "lstm", "where_accuracy", "W acc", "position")
    with pytest.raises(ValueError, match="predicts one cell of a square grid"):
        AuxTask("where", "W", heading_label, 1, 8, "lstm", "where_accuracy", "W acc", "position", "where_cells")
    assert AUX_TASKS["p"].distance_metric == "position_grid_distance" and AUX_TASKS["d2"].view == "depth"


def test_the_nearness_head_labels_each_lidar_sector_by_its_nearest_range():
    from navga3c.model.aux_tasks import AUX_TASKS, NEARNESS_SECTORS, nearness_label
    from navga3c.model.network import NavGA3CNet
    from navga3c.model.presets import model_name, preset

    ranges = np.full(64, 10.0)
    ranges[0], ranges[9], ranges[63] = 0.2, 0.45, 1.2  # first sector touching, second near, last farther
    label = nearness_label({"lidar": ranges})
    assert label.shape == (NEARNESS_SECTORS,) and list(label) == [0, 3, 7, 7, 7, 7, 7, 6]
    assert model_name("d1d2n") == "NavGA3C+D1D2N" and AUX_TASKS["n"].classes == 8
    net = NavGA3CNet(32, 32, aux=preset("d1d2n"))
    assert [task.name for task in net.aux_tasks] == ["d1", "d2", "n"] and hasattr(net, "n")
