"""The evaluation's episode loop: a policy drives numbered episodes on fleets of any simulator backend
(:func:`~navga3c.envs.fleets.make_fleet`), over the maps an evaluation names, and the results are summed up
into the metrics of ``eval.json``.

Episode ``i`` starts from ``reset(seed=seed + i)`` and samples its actions from its own generator, so its
result does not depend on how many episodes are driven at once. An :class:`EpisodeRecorder` may watch every
step of every episode (the rosbag2 recorder of ``navga3c eval --bag`` is one).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from navga3c.envs.fleets import Fleet, make_fleet
from navga3c.envs.metrics import EPISODE_METRICS, SUCCESS_CELLS, summarize
from navga3c.envs.pointnav import GOAL_METRICS, summarize_goals
from navga3c.evaluation.policies import Episode, FleetPolicy
from navga3c.sim.map_sources import MapSource, procedural_families
from navga3c.sim.maps import Map
from navga3c.sim.procedural import FAMILIES, TEST_SEEDS, VALIDATION_SEEDS, GeneratorConfig, generate

PROCEDURAL = "procedural"  # the map argument for held-out procedural maps: episode i on test map i
VALIDATION = "validation"  # episode i on validation map i (seed 1000 + i): the maps choices are made on
# Either with ":FAMILY" (procedural:halls, validation:slots): the maps of that family (corridors without).
GENERATED_SETS = {PROCEDURAL: ("test", TEST_SEEDS), VALIDATION: ("validation", VALIDATION_SEEDS)}


def generated_set(kind: str, family: str) -> str:
    """The map argument of a family's test (``kind`` PROCEDURAL) or validation (VALIDATION) maps: the bare
    kind for the corridors, ``kind:family`` for the others."""
    return kind if family == FAMILIES[0] else f"{kind}:{family}"


class EpisodeRecorder(Protocol):
    """Watches every episode of an evaluation, step by step (episodes of several robots interleave)."""

    def begin(self, episode: int, env: Any, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        """Episode ``episode`` starts on ``env`` with this observation."""

    def step(
        self,
        episode: int,
        env: Any,
        action: int,
        obs: dict[str, np.ndarray],
        info: dict[str, Any],
        predictions: dict[str, np.ndarray],
    ) -> None:
        """``action`` was taken; what followed, and what the policy's heads predicted before it."""

    def end(self, episode: int) -> None:
        """Episode ``episode`` is over."""


def _pose(info: dict[str, Any]) -> tuple[float, float, float]:
    x, y, yaw = (float(v) for v in info["pose"])
    return x, y, yaw


def run_episodes(
    fleet: Fleet,
    policy: FleetPolicy,
    episodes: int,
    seed: int,
    recorder: EpisodeRecorder | None = None,
    first: int = 0,
    maps: Sequence[Map] | None = None,
) -> list[dict[str, Any]]:
    """Drive ``episodes`` on the fleet; return each episode in order: its reward, navigation metrics and poses.
    ``recorder`` sees them numbered from ``first`` (the evaluation's numbers, over all its maps); ``maps``:
    episode ``i`` on ``maps[i]`` (a fleet over a map distribution), else on the fleet's map."""
    envs = fleet.envs
    upcoming = iter(range(episodes))
    running: list[Episode | None] = [None] * len(envs)
    observations: list[dict[str, np.ndarray]] = [{} for _ in envs]
    infos: list[dict[str, Any]] = [{} for _ in envs]

    def start_next(robot: int) -> None:
        """Start the next episode on ``robot``; with none left, park it at the start pose (stepped, unused)."""
        index = next(upcoming, None)
        options = {"map": maps[index]} if maps is not None and index is not None else None
        observations[robot], infos[robot] = envs[robot].reset(seed=None if index is None else seed + index,
                                                              options=options)  # fmt: skip
        policy.start(robot)
        if index is None:
            running[robot] = None
        else:
            running[robot] = Episode(index, np.random.default_rng([seed + index, 1]), poses=[_pose(infos[robot])])
            if recorder is not None:
                recorder.begin(first + index, envs[robot], observations[robot], infos[robot])

    for robot in range(len(envs)):
        start_next(robot)
    finished: dict[int, dict[str, Any]] = {}
    while any(running):
        actions = policy.actions(envs, observations, infos, running)
        for robot, (obs, reward, terminated, truncated, info) in enumerate(fleet.step(actions)):
            observations[robot], infos[robot] = obs, info
            episode = running[robot]
            if episode is not None:
                episode.reward += reward
                episode.poses.append(_pose(info))
                if recorder is not None:
                    heads = policy.predictions(robot)
                    recorder.step(first + episode.index, envs[robot], actions[robot], obs, info, heads)
                if terminated or truncated:
                    finished[episode.index] = {
                        "reward": episode.reward,
                        **{k: info[k] for k in ("path_m", "max_displacement_m", "coverage_cells")},
                        "collided": bool(info["collision"]),
                        "steps": len(episode.poses) - 1,
                        "poses": episode.poses,
                        **_goal_result(info, terminated),
                    }
                    if recorder is not None:
                        recorder.end(first + episode.index)
            if terminated or truncated:
                start_next(robot)
    return [finished[i] for i in range(episodes)]


def _goal_result(info: dict[str, Any], terminated: bool) -> dict[str, Any]:
    """A PointNav episode's goal, its metrics and whether it ended with the stop action (nothing for the wander
    task)."""
    if "goal" not in info:
        return {}
    goal_x, goal_y = (float(v) for v in info["goal"])
    stopped = terminated and not info["collision"]
    return {"goal_x": goal_x, "goal_y": goal_y, "stopped": stopped, **{k: info[k] for k in GOAL_METRICS}}


def map_blocks(map: str | Map, episodes: int) -> list[tuple[str | Map, int]]:
    """The maps an evaluation drives and how many episodes on each: ``procedural[:FAMILY]``
    (``validation[:FAMILY]``) is one episode on each of the first ``episodes`` test (validation) maps of the
    family, any other map all episodes."""
    kind, _, family = map.partition(":") if isinstance(map, str) else (None, "", "")
    if kind in GENERATED_SETS:
        name, seeds = GENERATED_SETS[kind]
        families = procedural_families(f"{PROCEDURAL}:{family}" if family else PROCEDURAL)
        if families is None or len(families) != 1:
            raise ValueError(f"--map {map}: evaluate one family at a time ({', '.join(FAMILIES)})")
        if episodes > len(seeds):
            raise ValueError(f"--map {map} has {len(seeds)} {name} maps; asked for {episodes} episodes")
        config = GeneratorConfig(family=families[0])
        return [(generate(seed, config), 1) for seed in seeds[:episodes]]
    return [(map, episodes)]


def fleet_blocks(
    map: str | Map, episodes: int, backend: str
) -> list[tuple[str | Map | MapSource, list[Map] | None, int]]:
    """The fleets an evaluation drives, as (the fleet's map argument, each episode's map or None, episodes):
    the blocks of :func:`map_blocks`, a fleet each, except that the embedded simulator drives a generated
    set's maps as one fleet, a map per episode (its policy's steps batched over the robots)."""
    blocks = map_blocks(map, episodes)
    if backend == "embedded" and len(blocks) > 1:
        maps = [world for world, _ in blocks if isinstance(world, Map)]
        return [(MapSource(maps), maps, len(maps))]
    return [(world, None, count) for world, count in blocks]


def measure(
    policy: FleetPolicy,
    episodes: int,
    robots: int,
    seed: int,
    header: dict[str, Any],
    map: str | Map,
    backend: str = "embedded",
    recorder: EpisodeRecorder | None = None,
    **env_options: Any,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Drive ``episodes`` with ``policy`` on ``backend`` fleets of up to ``robots`` robots with ``env_options``
    over the maps of :func:`map_blocks` (``recorder`` watching); the metrics (``header`` first, the episodes
    last) and each episode's result with its poses."""
    if episodes < 1 or robots < 1:
        raise ValueError(f"episodes and robots must be at least 1, got {episodes} and {robots}")
    results: list[dict[str, Any]] = []
    for source, maps, count in fleet_blocks(map, episodes, backend):
        fleet = make_fleet(backend, min(robots, count), 0, source, render_mode="rgb_array", **env_options)
        policy.begin(len(fleet.envs))
        try:
            block = run_episodes(fleet, policy, count, seed + len(results), recorder, len(results), maps)
            worlds = maps or [fleet.envs[0].unwrapped.world] * count  # type: ignore[attr-defined]
        finally:  # a failing evaluation does not keep its GL contexts (or its simulators)
            fleet.close()
        results += [{**r, "map": w.name, "map_width_m": w.width, "map_height_m": w.height}
                    for r, w in zip(block, worlds, strict=True)]  # fmt: skip
    max_steps = env_options["max_steps"]
    pointnav = env_options.get("task") == "pointnav"
    goal_keys = ("goal_x", "goal_y", "stopped", *GOAL_METRICS) if pointnav else ()
    keys = ("reward", *EPISODE_METRICS, *goal_keys, "map", "map_width_m", "map_height_m")
    per_episode = [{k: r[k] for k in keys} for r in results]
    metrics: dict[str, Any] = {
        **header,
        "map": map if isinstance(map, str) else map.name,
        "max_steps": max_steps,
        "random_start": env_options["random_start"],
        "task": env_options.get("task", "wander"),
        "spin_in_place": env_options.get("spin_in_place", False),
        "reward_kind": env_options["reward"].kind,
        "episodes": episodes,
        "mean_reward": float(np.mean([r["reward"] for r in results])),
        "mean_distance": float(np.mean([r["path_m"] for r in results])),
        **summarize(per_episode, max_steps, SUCCESS_CELLS),
        **(summarize_goals(per_episode) if pointnav else {}),
        "full_episode_rate": float(np.mean([not r["collided"] and r["steps"] >= max_steps for r in results])),
        **policy.metrics(),
        "per_episode": per_episode,
    }
    return metrics, results
