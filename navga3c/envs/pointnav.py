"""PointNav: reach a goal given relative to the robot, and stop there (as Habitat's PointNav, Anderson et al.
2018, "On Evaluation of Embodied Navigation Agents"), with the paper's robot, camera and maps.

- **Episode**: a start pose (random clear pose, or the map's start) and a goal drawn uniformly among the
  points the robot's centre can reach (:class:`~navga3c.envs.geodesic.FreeSpace`) whose geodesic distance
  from the start is in [``goal_min_m``, ``goal_max_m``]; if the start has none, another start is drawn,
  up to ``START_TRIES`` times.
- **Goal sensor** (``goal`` in the observation, "GPS + compass"): the straight-line distance to the goal
  in metres and the cosine and sine of its bearing in the robot's frame (left positive).
- **Actions**: the 21 turn rates at 0.2 m/s, and ``STOP`` (22nd), which ends the episode (then, with
  ``spin_in_place``, the two spins in place). **Success**:
  stopping with the goal at most ``success_radius`` (geodesic) away.
- **Reward**: ``distance_weight`` × the decrease of the geodesic distance to the goal, minus ``slack`` each
  step, plus ``success_reward`` on success; hitting a wall ends the episode with ``-collision_penalty``
  (Habitat's shape, with weights for a robot that drives 2 cm a step); stopping away from the goal ends
  it with ``-failed_stop_penalty`` (Habitat: 0), less than a wall costs: a young policy then stops
  often, and so finds the success a stop near the goal brings, before it learns to drive there (when
  stopping cost as much as a wall, some runs learned to drive to the goal first and then never
  stopped). Stopping early forfeits the distance still to close, so it pays only a policy that cannot
  drive yet.
- **Metrics** (in ``info`` at every step, as if the episode ended there): ``success``, ``spl`` = success ×
  shortest / max(path, shortest), ``soft_spl`` = max(0, 1 − final / shortest) × shortest / max(path,
  shortest), ``goal_distance_m`` (geodesic, now) and ``shortest_m`` (geodesic, from the start).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from navga3c.envs.geodesic import DistanceField, FreeSpace
from navga3c.envs.metrics import wilson_interval
from navga3c.envs.tasks import NUM_ACTIONS, Pose, StepOutcome, Task
from navga3c.sim.maps import Map, MapError

STOP = NUM_ACTIONS  # the stop action's index
START_TRIES = 20
GOAL_METRICS = ("success", "spl", "soft_spl", "goal_distance_m", "shortest_m")  # per episode, from ``info``


class PointNavConfig(BaseModel):
    """Goals, success and reward of the PointNav task (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    goal_min_m: float = Field(2.0, gt=0, description="shortest geodesic distance from the start to a goal")
    goal_max_m: float = Field(10.0, gt=0, description="longest geodesic distance from the start to a goal")
    success_radius: float = Field(
        0.3, gt=0, description="geodesic distance to the goal within which stopping succeeds (2 robot radii)"
    )
    distance_weight: float = Field(5.0, ge=0, description="reward per metre the geodesic distance to the goal shrinks")
    slack: float = Field(0.005, ge=0, description="taken off every step")
    success_reward: float = Field(5.0, ge=0, description="reward for stopping within the success radius")
    collision_penalty: float = Field(2.0, ge=0, description="reward of the step that hits a wall is minus this")
    failed_stop_penalty: float = Field(
        0.5, ge=0, description="taken off for stopping outside the success radius (less than a wall)"
    )

    @model_validator(mode="after")
    def _range(self) -> PointNavConfig:
        if self.goal_max_m < self.goal_min_m:
            raise ValueError(f"goal_max_m ({self.goal_max_m}) is below goal_min_m ({self.goal_min_m})")
        return self


def spl(success: bool, shortest: float, path: float) -> float:
    """Success weighted by (normalised inverse) path length."""
    return float(success) * shortest / max(path, shortest) if shortest > 0 else float(success)


def soft_spl(final: float, shortest: float, path: float) -> float:
    """Progress towards the goal (1 − final / shortest, at least 0) weighted as :func:`spl` weights success."""
    if shortest <= 0:
        return 1.0
    return max(0.0, 1.0 - final / shortest) * shortest / max(path, shortest)


class PointNavTask(Task):
    """Go to the goal and stop there (see the module docstring)."""

    name = "pointnav"

    def __init__(self, config: PointNavConfig, robot_radius: float, spin_in_place: bool = False) -> None:
        super().__init__(spin_in_place)
        self.config, self.robot_radius = config, robot_radius
        self._space: FreeSpace | None = None
        self._field: DistanceField | None = None
        self._distance = self._shortest = 0.0
        self._path = 0.0
        self._success: bool | None = None
        self._start = (0.0, 0.0)

    def space(self, world: Map) -> FreeSpace:
        """Where the robot's centre may be on ``world`` (kept while the map stays)."""
        if self._space is None or self._space.world is not world:
            self._space = FreeSpace(world, self.robot_radius)
        return self._space

    @property
    def field(self) -> DistanceField:
        """The episode's geodesic distances to its goal."""
        if self._field is None:
            raise RuntimeError("no PointNav episode has begun")
        return self._field

    def begin(self, world: Map, draw_start: Callable[[], Pose], rng: np.random.Generator) -> Pose:
        space = self.space(world)
        low, high = self.config.goal_min_m, self.config.goal_max_m
        farthest = 0.0
        for _ in range(START_TRIES):
            start = draw_start()
            try:
                from_start = space.field(start[0], start[1])
            except ValueError:
                continue
            goals = from_start.cells_between(low, high)
            farthest = max(farthest, from_start.farthest())
            if len(goals):
                row, col = goals[int(rng.integers(len(goals)))]
                self._field = space.field(*space.point(int(row), int(col)))
                return start
        raise MapError(
            f"map {world.name!r}: no goal {low:g}–{high:g} m (geodesic) from any of {START_TRIES} start poses "
            f"(the farthest reachable point was {farthest:.1f} m away); choose another goal range"
        )

    def placed(self, pose: np.ndarray, free: np.ndarray, cell_size: float) -> None:
        self._distance = self._shortest = self.field.at(float(pose[0]), float(pose[1]))
        self._path, self._success = 0.0, None
        self._start = (float(pose[0]), float(pose[1]))

    def outcome(
        self, action: int, pose: np.ndarray, moved: float, ranges: np.ndarray, collided: bool, path_m: float
    ) -> StepOutcome:
        config = self.config
        self._path = path_m
        if collided:
            self._success = False
            return StepOutcome(-config.collision_penalty, True, False)
        distance = self.field.at(float(pose[0]), float(pose[1]))
        if not math.isfinite(distance):  # off the raster's reach for a moment: no shaping this step
            distance = self._distance
        reward = config.distance_weight * (self._distance - distance) - config.slack
        self._distance = distance
        if action == STOP:
            self._success = distance <= config.success_radius
            verdict = config.success_reward if self._success else -config.failed_stop_penalty
            return StepOutcome(reward + verdict, True, self._success)
        return StepOutcome(reward, False)

    def goal(self, pose: np.ndarray) -> np.ndarray:
        gx, gy = self.field.goal
        dx, dy = gx - float(pose[0]), gy - float(pose[1])
        bearing = math.atan2(dy, dx) - float(pose[2])
        return np.array([math.hypot(dx, dy), math.cos(bearing), math.sin(bearing)], np.float32)

    def info(self) -> dict[str, Any]:
        success = bool(self._success)
        return {
            "goal": np.array(self.field.goal),
            "goal_distance_m": self._distance,
            "shortest_m": self._shortest,
            "success": success,
            "spl": spl(success, self._shortest, self._path),
            "soft_spl": soft_spl(self._distance, self._shortest, self._path),
            "geodesic": self.field,  # for the shortest-path oracle; not an observation
        }

    def drawing(self) -> dict[str, Any]:
        route = self.field.path_from(*self._start, math.inf)
        return {"goal": self.field.goal, "route": route, "goal_radius": self.config.success_radius}

    def reward_bounds(self) -> tuple[float, float]:
        config = self.config
        most_per_step = config.distance_weight * 0.5  # far more than a step of 0.1 s at 0.2 m/s closes
        worst = max(config.collision_penalty, config.failed_stop_penalty + most_per_step)
        return -(worst + config.slack), config.success_reward + most_per_step


def summarize_goals(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Over PointNav episodes (each with :data:`GOAL_METRICS`): the success rate with its 95% interval, the
    means of SPL, soft SPL, the final and the shortest geodesic distance to the goal."""
    n = len(episodes)
    if not n:
        raise ValueError("no episodes to summarise")
    successes = sum(bool(e["success"]) for e in episodes)
    return {
        "success_rate": successes / n,
        "success_rate_ci95": list(wilson_interval(successes, n)),
        "spl": sum(e["spl"] for e in episodes) / n,
        "soft_spl": sum(e["soft_spl"] for e in episodes) / n,
        "mean_goal_distance_m": sum(e["goal_distance_m"] for e in episodes) / n,
        "mean_shortest_m": sum(e["shortest_m"] for e in episodes) / n,
    }


def recomputed(
    world: Map, poses: list[tuple[float, float]], goal: tuple[float, float], stopped: bool, collided: bool,
    config: PointNavConfig, robot_radius: float,
) -> dict[str, Any]:  # fmt: skip
    """An episode's :data:`GOAL_METRICS` from its recorded positions (start first), goal, and whether it ended
    with the stop action or on a wall: what anyone can compute again from ``eval-trajectories.csv``."""
    field = FreeSpace(world, robot_radius).field(*goal)
    shortest = field.at(*poses[0])
    final = field.at(*poses[-1])
    path = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(poses, poses[1:], strict=False))
    success = stopped and not collided and final <= config.success_radius
    return {
        "success": success,
        "spl": spl(success, shortest, path),
        "soft_spl": soft_spl(final, shortest, path),
        "goal_distance_m": final,
        "shortest_m": shortest,
    }


def check_goal_range(world: Map, config: PointNavConfig, robot_radius: float) -> None:
    """Refuse a goal range that ``world`` cannot hold: its longest geodesic distance (estimated by a double
    sweep from the start: the point farthest from the start, then the point farthest from that) is below
    ``goal_min_m``.

    :raises MapError: the range is out of the map's reach
    """
    space = FreeSpace(world, robot_radius)
    x, y, _ = world.start_pose
    sweep = space.field(x, y)
    row, col = np.unravel_index(np.where(np.isfinite(sweep.distances), sweep.distances, -1).argmax(), space.shape)
    longest = space.field(*space.point(int(row), int(col))).farthest()
    if longest < config.goal_min_m:
        raise MapError(
            f"map {world.name!r}: its longest path is {longest:.1f} m, shorter than the PointNav goal range "
            f"{config.goal_min_m:g}–{config.goal_max_m:g} m (pointnav.goal_min_m)"
        )
