"""A run's network: built for its config (:func:`network`), and trained, for whatever drives with it
afterwards (evaluation, a ROS robot)."""

from __future__ import annotations

from pathlib import Path

from navga3c.envs.tasks import task_shape
from navga3c.ga3c.checkpoint import CheckpointError, load_into
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder
from navga3c.model.network import NavGA3CNet


def network(config: TrainConfig) -> NavGA3CNet:
    """A fresh network for a run's camera, task (its actions and goal input) and auxiliary tasks."""
    shape = task_shape(config.task, config.spin_in_place)
    return NavGA3CNet(
        config.image_size, config.image_size, shape.num_actions, aux=config.aux, goal_size=shape.goal_size
    )


def has_weights(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds weights to drive with (a checkpoint or its final ``model.pt``): a clone keeps
    the results of most finished runs, not their weights."""
    folder = RunFolder(run_dir)
    return folder.final_weights.is_file() or bool(folder.checkpoints().paths())


def load_trained(run_dir: Path, checkpoint: Path | None = None, device: str = "cpu") -> tuple[NavGA3CNet, TrainConfig]:
    """The network of a run, in eval mode, and the run's config.

    :param run_dir: a run folder written by ``navga3c train``
    :param checkpoint: the checkpoint to load; default the run's latest, else its final ``model.pt``
    :param device: the torch device to load onto
    :raises CheckpointError: no such run folder, or no checkpoint there that can be read
    """
    if not run_dir.is_dir():
        raise CheckpointError(f"{run_dir}: no such run folder")
    folder = RunFolder(run_dir)
    config = TrainConfig.load(folder.config)
    checkpoints = folder.checkpoints(config.keep_checkpoints)
    if checkpoint is None and not checkpoints.paths() and folder.final_weights.is_file():
        checkpoint = folder.final_weights
    path = checkpoint or checkpoints.latest()
    net = network(config).to(device)
    load_into(net, path, device)
    net.eval()
    return net, config
