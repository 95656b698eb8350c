"""Predictor and trainer threads: floating-point mode, and how a trainer batches rollouts."""

import numpy as np
import torch

from navga3c.bench.train_bench import synthetic_rollout
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.workers import Worker, collate


def _rollout(config: TrainConfig, length: int):
    rollout = synthetic_rollout(config.image_size, length, np.random.default_rng(0))
    rollout.rewards[:] = 1.0
    return rollout


def test_worker_threads_flush_denormal_floats_and_leave_other_threads_alone():
    tiny = torch.tensor([1e-39])  # below float32's smallest normal number

    class Probe(Worker):
        def step(self) -> None:
            self.seen = float(tiny * 1.0)
            self.stop_event.set()

    probe = Probe("probe", lambda name, error: None)
    probe.start()
    probe.join(timeout=10)
    assert probe.seen == 0.0, "a predictor or trainer thread computes denormals as zero"
    assert float(tiny * 1.0) > 0.0, "the calling thread's floating-point mode is not changed"


def test_collate_pads_and_masks_short_rollouts():
    config = TrainConfig(image_size=32)
    batch = collate([_rollout(config, 4), _rollout(config, 2)], torch.device("cpu"))
    assert batch.rgb.shape == (4, 2, 32, 32, 3) and batch.frames == 6
    torch.testing.assert_close(batch.targets.mask, torch.tensor([[1.0, 1], [1, 1], [1, 0], [1, 0]]))
    assert (batch.rgb[2:, 1] == 0).all() and (batch.versions[2:, 1] == -1).all()
