"""The supervised auxiliary tasks of the paper (§II-A, Fig. 1), one spec each; everything else derives from it.

A task says where its ground truth comes from (a function of the environment's ``info``), how many cells it
predicts and how many classes each cell has, which layer feeds its head, and the name of its evaluation
metric. The network's heads, the losses (a cross-entropy per cell scaled by the task's β), the rollouts'
label fields, the evaluation accuracies, the logged losses and the Table I columns are all made from
``AUX_TASKS``, so a new task is one :func:`register_aux_task` call (and a preset that gives it a β).

- D1: the 4 × 16 depth label from the CNN encoder; D2: the same from the top LSTM;
- P: the robot's cell of the 16 × 16 grid over the map, from the top LSTM;
- N (beyond the paper): nearness, a collision-risk head: the lidar's nearest range in each of
  ``NEARNESS_SECTORS`` equal sectors of its 90°, quantised by ``NEARNESS_EDGES`` (finest where the robot,
  0.15 m in radius and unable to stop, is about to touch), from the top LSTM.

Free of PyTorch: agent processes read the labels through it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from navga3c.envs.signals import DEPTH_CLASSES, DEPTH_COLS, DEPTH_ROWS, POSITION_GRID

Source = Literal["encoder", "lstm"]
View = Literal["depth", "position"]  # a depth label of the image, or a cell of the grid over the map


@dataclass(frozen=True)
class AuxTask:
    """One supervised auxiliary task (see the module docstring)."""

    name: str  # key in presets and configs, prefix of its logged loss and accuracy ("d1_loss")
    title: str  # short name on the progress line ("D1")
    label: Callable[[dict[str, Any]], np.ndarray]  # info → int labels, shape (cells,)
    cells: int  # predictions per step
    classes: int  # classes per cell
    source: Source  # the layer that feeds the head: the CNN encoder or the top LSTM
    metric: str  # evaluation key: share of cells predicted right
    column: str  # its title in the Table I summary
    view: View | None = None  # what the Fig. 4 picture draws from its head, if anything
    distance_metric: str | None = None  # a position task's evaluation key: mean grid cells off the truth

    def __post_init__(self) -> None:
        if (self.view == "position") != (self.distance_metric is not None):
            raise ValueError(f"auxiliary task {self.name!r}: a position task, and only one, has a distance_metric")
        if self.view == "position" and (self.cells != 1 or math.isqrt(self.classes) ** 2 != self.classes):
            raise ValueError(f"auxiliary task {self.name!r}: a position task predicts one cell of a square grid")


def depth_cells_label(info: dict[str, Any]) -> np.ndarray:
    return np.asarray(info["depth_label"], dtype=np.int64).reshape(-1)


def position_cell_label(info: dict[str, Any]) -> np.ndarray:
    return np.array([info["position_label"]], dtype=np.int64)


NEARNESS_SECTORS = 8
NEARNESS_EDGES = np.array([0.25, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5])  # metres: 8 classes


def nearness_label(info: dict[str, Any]) -> np.ndarray:
    """The class of the nearest lidar range in each sector, right to left (the scan's order)."""
    sectors = np.array_split(np.asarray(info["lidar"], dtype=np.float64), NEARNESS_SECTORS)
    return np.digitize([sector.min() for sector in sectors], NEARNESS_EDGES).astype(np.int64)


AUX_TASKS: dict[str, AuxTask] = {}


def register_aux_task(task: AuxTask) -> AuxTask:
    """Make ``task`` known to every part (heads, losses, labels, metrics, logs, tables); a preset that gives
    it a β (:data:`navga3c.model.presets.PRESETS`) trains it.

    :raises ValueError: another task of that name is registered
    """
    if task.name in AUX_TASKS and AUX_TASKS[task.name] != task:
        raise ValueError(f"an auxiliary task named {task.name!r} is already registered")
    AUX_TASKS[task.name] = task
    return task


DEPTH_CELLS = DEPTH_ROWS * DEPTH_COLS
for _task in (  # fmt: skip
    AuxTask(
        "d1", "D1", depth_cells_label, DEPTH_CELLS, DEPTH_CLASSES, "encoder", "d1_depth_accuracy", "D1 acc", "depth"
    ),
    AuxTask("d2", "D2", depth_cells_label, DEPTH_CELLS, DEPTH_CLASSES, "lstm", "d2_depth_accuracy", "D2 acc", "depth"),
    AuxTask(
        "p",
        "P",
        position_cell_label,
        1,
        POSITION_GRID**2,
        "lstm",
        "position_accuracy",
        "P top-1",
        "position",
        "position_grid_distance",
    ),
    AuxTask("n", "N", nearness_label, NEARNESS_SECTORS, len(NEARNESS_EDGES) + 1, "lstm", "nearness_accuracy", "N acc"),
):
    register_aux_task(_task)


def tasks_of(weights: Mapping[str, float]) -> list[AuxTask]:
    """The tasks a preset's β weights switch on, in registration order."""
    unknown = sorted(set(weights) - set(AUX_TASKS))
    if unknown:
        raise ValueError(f"unknown auxiliary task {', '.join(unknown)}: known are {', '.join(AUX_TASKS)}")
    return [task for name, task in AUX_TASKS.items() if weights.get(name, 0.0)]
