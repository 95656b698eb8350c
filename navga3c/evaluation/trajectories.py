"""Every pose of every evaluation episode in a CSV beside its ``eval.json``, from which the navigation metrics
can be recomputed; kept runs hold it xz-compressed."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from navga3c.ga3c.run_folder import read_rows

Pose = tuple[float, float, float]  # x, y (metres), yaw (rad)


def trajectories_path(json_path: Path) -> Path:
    """The trajectories CSV written beside an evaluation's JSON (``eval.json`` → ``eval-trajectories.csv``)."""
    return json_path.with_name(f"{json_path.stem}-trajectories.csv")


def write_trajectories(path: Path, results: Sequence[dict[str, Any]]) -> None:
    """``episode,step,x,y,yaw``, one row per pose of each result's ``poses``, the start pose as step 0
    (floats written exactly); PointNav episodes' goal too, on every row (``goal_x,goal_y``)."""
    goals = bool(results) and "goal_x" in results[0]
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(("episode", "step", "x", "y", "yaw") + (("goal_x", "goal_y") if goals else ()))
        for episode, result in enumerate(results):
            goal = (repr(result["goal_x"]), repr(result["goal_y"])) if goals else ()
            writer.writerows(
                (episode, step, repr(x), repr(y), repr(yaw), *goal) for step, (x, y, yaw) in enumerate(result["poses"])
            )


def read_trajectories(path: Path) -> list[list[Pose]]:
    """The poses of each episode of a trajectories CSV, plain or xz-compressed (``.csv.xz``, as kept runs
    hold them in git)."""
    episodes: list[list[Pose]] = []
    for row in read_rows(path):
        if int(row["episode"]) == len(episodes):
            episodes.append([])
        episodes[-1].append((float(row["x"]), float(row["y"]), float(row["yaw"])))
    return episodes


def read_goals(path: Path) -> list[tuple[float, float]]:
    """The goal of each PointNav episode of a trajectories CSV."""
    goals: list[tuple[float, float]] = []
    for row in read_rows(path):
        if int(row["episode"]) == len(goals):
            goals.append((float(row["goal_x"]), float(row["goal_y"])))
    return goals
