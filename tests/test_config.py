"""The training config: bad values refused with the field named, named settings, nested fields, saved
and loaded whole, older run folders read."""

from pathlib import Path

import pytest
import torch
import yaml

from navga3c.ga3c.config import TrainConfig, merged, settings
from navga3c.ga3c.server import resolve_device


def test_bad_config_values_are_refused():
    with pytest.raises(ValueError, match="unknown model preset 'd3'"):
        TrainConfig(model="d3")
    with pytest.raises(ValueError, match="agents"):
        TrainConfig(agents=0)
    with pytest.raises(ValueError, match="image_size"):
        TrainConfig(image_size=8)
    with pytest.raises(ValueError, match="queued_rollouts"):
        TrainConfig(queued_rollouts=0)
    with pytest.raises(ValueError, match="frames is null and there is no time_limit"):
        TrainConfig(frames=None)
    assert TrainConfig(frames=None, time_limit=60).frames is None, "by the clock alone"
    assert TrainConfig(robots_per_agent=5).rollout_credits == 5, "one waiting rollout per robot unless set"
    assert TrainConfig(robots_per_agent=5, queued_rollouts=2).rollout_credits == 2
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="CUDA is not available"):
            resolve_device("cuda")


def test_reward_and_named_settings_are_part_of_the_saved_config(tmp_path: Path):
    config = TrainConfig(**merged(settings("paper"), {"reward": {"kind": "path"}}, {"reward": {"novelty_cell": 0.5}}))
    assert config.optimizer == "ga3c-rmsprop" and config.loss.reduction == "sum"
    assert config.grad_clip is None and config.loss.log_floor == "max", "GA3C: no clipping, log(max(π, ε))"
    assert config.reward.kind == "path" and config.reward.novelty_cell == 0.5, "nested fields merge one by one"
    config.save(tmp_path / "config.yaml")
    assert TrainConfig.load(tmp_path / "config.yaml") == config
    old = TrainConfig().model_dump()
    del old["reward"]  # a run saved before the reward was in the config trained with the path reward
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(old))
    assert TrainConfig.load(tmp_path / "config.yaml").reward.kind == "path"
    with pytest.raises(ValueError, match="unknown settings 'fast': choose one of default, paper"):
        settings("fast")
    with pytest.raises(ValueError, match="kind"):
        TrainConfig(reward={"kind": "speed"})
