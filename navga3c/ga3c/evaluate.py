"""``navga3c eval``: drive episodes with a trained checkpoint or a scripted baseline and measure what the
paper reports (reward and distance per episode, collisions), the navigation metrics of
:mod:`navga3c.envs.metrics` (path, largest displacement, coverage, collisions per km, success), and how
well the auxiliary heads predict depth and position. Every pose of every episode goes to a trajectories
CSV beside the JSON, from which the metrics can be recomputed. The pictures of the first episode, in the
form of the paper's Fig. 4, can go to a video (:class:`VideoSink`).
"""

from __future__ import annotations

import csv
import json
import lzma
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import imageio.v2 as imageio
import numpy as np
import torch

from navga3c.envs.base import NUM_ACTIONS
from navga3c.envs.baselines import Baseline, baseline
from navga3c.envs.fleets import RobotFleet
from navga3c.envs.metrics import EPISODE_METRICS, SUCCESS_CELLS, summarize
from navga3c.envs.signals import POSITION_GRID, RewardConfig
from navga3c.ga3c.checkpoint import CheckpointError, load_into
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.link import OBSERVATION_KEYS
from navga3c.ga3c.run_folder import EVAL_FILE, RANDOM_POLICY_EVAL_FILE, RunFolder
from navga3c.model.network import LSTMState, NavGA3CNet
from navga3c.prediction_view import prediction_frame
from navga3c.sim.maps import Map
from navga3c.sim.procedural import TEST_SEEDS, VALIDATION_SEEDS, generate
from navga3c.sim.randomization import RandomizationConfig

EVAL_ROBOTS = 10  # episodes driven at once, as one fleet
BASELINE_IMAGE_SIZE = 32  # the baselines do not look at the camera: a small image is rendered for speed
FrameSink = Callable[[int, np.ndarray], None]


class VideoSink:
    """Writes pictures to an MP4 (or GIF) as they come, so a long episode needs no memory."""

    def __init__(self, path: Path, fps: int = 10) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        options = {"duration": 1000 / fps, "loop": 0} if path.suffix == ".gif" else {"fps": fps}
        self.path, self._writer = path, imageio.get_writer(path, **options)

    def __call__(self, step: int, picture: np.ndarray) -> None:
        self._writer.append_data(picture)

    def close(self) -> None:
        self._writer.close()


def load_trained(run_dir: Path, checkpoint: Path | None = None, device: str = "cpu") -> tuple[NavGA3CNet, TrainConfig]:
    """The network of a run (its latest checkpoint unless one is named, else its final ``model.pt``) and the
    run's config."""
    if not run_dir.is_dir():
        raise CheckpointError(f"{run_dir}: no such run folder")
    folder = RunFolder(run_dir)
    config = TrainConfig.load(folder.config)
    checkpoints = folder.checkpoints(config.keep_checkpoints)
    if checkpoint is None and not checkpoints.paths() and folder.final_weights.is_file():
        checkpoint = folder.final_weights
    path = checkpoint or checkpoints.latest()
    net = NavGA3CNet(config.image_size, config.image_size, aux=config.aux).to(device)
    load_into(net, path, device)
    net.eval()
    return net, config


def batch_tensors(observations: list[dict[str, np.ndarray]], device: str) -> list[torch.Tensor]:
    """Observations of several robots as the network's (T=1, B=robots, ...) inputs."""
    return [torch.from_numpy(np.stack([obs[k] for obs in observations]))[None].to(device) for k in OBSERVATION_KEYS]


def _grid_distance(a: int, b: int) -> float:
    (ra, ca), (rb, cb) = divmod(a, POSITION_GRID), divmod(b, POSITION_GRID)
    return math.hypot(ra - rb, ca - cb)


@dataclass
class _Episode:
    """One evaluation episode on one robot of the fleet: its index, its own action sampler, its reward and
    its poses (x, y, yaw) from the start."""

    index: int
    rng: np.random.Generator
    reward: float = 0.0
    poses: list[tuple[float, float, float]] = field(default_factory=list)


class Driver(Protocol):
    """Chooses the actions of every robot of the fleet, one step at a time."""

    def begin(self, robots: int) -> None:
        """A fleet of ``robots`` robots is about to be driven."""

    def start(self, robot: int) -> None:
        """A new episode begins on ``robot``."""

    def actions(
        self, envs: list[Any], observations: list[dict[str, np.ndarray]], infos: list[dict[str, Any]], running: list
    ) -> list[int]:
        """An action for each robot (any action for robots whose ``running`` entry is None)."""


class BaselineDriver:
    """A scripted policy for every robot (:mod:`navga3c.envs.baselines`)."""

    def __init__(self, policy: Baseline) -> None:
        self.policy = policy

    def begin(self, robots: int) -> None:
        pass

    def start(self, robot: int) -> None:
        pass

    def actions(
        self, envs: list[Any], observations: list[dict[str, np.ndarray]], infos: list[dict[str, Any]], running: list
    ) -> list[int]:
        return [
            0 if e is None else self.policy(o, i, e.rng) for o, i, e in zip(observations, infos, running, strict=True)
        ]


class NetworkDriver:
    """A trained network for every robot, one batched forward pass per step. Measures how well each auxiliary
    head guesses (the share of its cells right, under its task's ``metric``; for P also how many grid cells
    off, ``position_grid_distance``) and draws the Fig. 4 picture of every step of episode 0 for ``frame_sink``."""

    def __init__(self, net: NavGA3CNet, greedy: bool, caption: str, frame_sink: FrameSink | None, device: str) -> None:
        self.net, self.greedy, self.caption, self.frame_sink, self.device = net, greedy, caption, frame_sink, device
        self.state: LSTMState = net.initial_state(1, device)
        self.hits: dict[str, list[float]] = {task.metric: [] for task in net.aux_tasks}
        self.grid_distances: list[float] = []

    def begin(self, robots: int) -> None:
        self.state = self.net.initial_state(robots, self.device)

    def start(self, robot: int) -> None:
        for part in self.state:
            part[robot] = 0.0

    def actions(
        self, envs: list[Any], observations: list[dict[str, np.ndarray]], infos: list[dict[str, Any]], running: list
    ) -> list[int]:
        with torch.no_grad():  # not inference_mode: a robot's state rows are zeroed in place
            out, self.state = self.net(*batch_tensors(observations, self.device), self.state)
        probs = torch.softmax(out.logits[0], -1).double().cpu().numpy()
        guesses = {name: logits[0].argmax(-1).cpu().numpy() for name, logits in out.aux.items()}  # (B, cells)
        position_probs = torch.softmax(out.aux["p"][0, :, 0], -1).cpu().numpy() if "p" in out.aux else None
        actions = []
        for robot, episode in enumerate(running):
            if episode is None:
                actions.append(0)
                continue
            info = infos[robot]
            for task in self.net.aux_tasks:
                self.hits[task.metric].append(float(np.mean(guesses[task.name][robot] == task.label(info))))
            guess = None if position_probs is None else int(guesses["p"][robot, 0])
            if guess is not None:
                self.grid_distances.append(_grid_distance(guess, info["position_label"]))
            if self.frame_sink is not None and episode.index == 0:
                shown = guesses.get("d2", guesses.get("d1"))  # the picture shows D2 where there is one
                depth = None if shown is None else shown[robot]
                probabilities = None if position_probs is None else position_probs[robot]
                self._draw(envs[robot], observations[robot], info, guess, depth, probabilities)
            if self.greedy:
                actions.append(int(probs[robot].argmax()))
            else:
                actions.append(int(episode.rng.choice(NUM_ACTIONS, p=probs[robot] / probs[robot].sum())))
        return actions

    def _draw(
        self,
        env: Any,
        obs: dict[str, np.ndarray],
        info: dict[str, Any],
        guess: int | None,
        depth: np.ndarray | None,
        position_probs: np.ndarray | None,
    ) -> None:
        assert self.frame_sink is not None
        true_depth = info["depth_label"]
        caption = f"{self.caption} | step {env.steps} | distance {info['path_m']:.2f} m"
        picture = prediction_frame(
            obs["rgb"],
            env.render(guess),
            true_depth,
            None if depth is None else depth.reshape(true_depth.shape),
            position_probs,
            caption,
        )
        self.frame_sink(env.steps, picture)

    def metrics(self) -> dict[str, float]:
        out = {metric: float(np.mean(hits)) for metric, hits in self.hits.items() if hits}
        if self.grid_distances:
            out["position_grid_distance"] = float(np.mean(self.grid_distances))
        return out


def _pose(info: dict[str, Any]) -> tuple[float, float, float]:
    x, y, yaw = (float(v) for v in info["pose"])
    return x, y, yaw


def _drive(fleet: RobotFleet, driver: Driver, episodes: int, seed: int) -> list[dict[str, Any]]:
    """Drive ``episodes`` on the fleet; return each episode in order: its reward, navigation metrics and poses."""
    envs = fleet.envs
    upcoming = iter(range(episodes))
    running: list[_Episode | None] = [None] * len(envs)
    observations: list[dict[str, np.ndarray]] = [{} for _ in envs]
    infos: list[dict[str, Any]] = [{} for _ in envs]

    def start_next(robot: int) -> None:
        """Start the next episode on ``robot``; with none left, park it at the start pose (stepped, unused)."""
        index = next(upcoming, None)
        observations[robot], infos[robot] = envs[robot].reset(seed=None if index is None else seed + index)
        driver.start(robot)
        running[robot] = None if index is None else _Episode(index, np.random.default_rng([seed + index, 1]))
        if index is not None:
            running[robot].poses.append(_pose(infos[robot]))  # type: ignore[union-attr]

    for robot in range(len(envs)):
        start_next(robot)
    finished: dict[int, dict[str, Any]] = {}
    while any(running):
        actions = driver.actions(envs, observations, infos, running)
        for robot, (obs, reward, terminated, truncated, info) in enumerate(fleet.step(actions)):
            observations[robot], infos[robot] = obs, info
            episode = running[robot]
            if episode is not None:
                episode.reward += reward
                episode.poses.append(_pose(info))
                if terminated or truncated:
                    finished[episode.index] = {
                        "reward": episode.reward,
                        **{k: info[k] for k in ("path_m", "max_displacement_m", "coverage_cells")},
                        "collided": bool(info["collision"]),
                        "steps": envs[robot].steps,
                        "poses": episode.poses,
                    }
            if terminated or truncated:
                start_next(robot)
    return [finished[i] for i in range(episodes)]


def trajectories_path(json_path: Path) -> Path:
    """The trajectories CSV written beside an evaluation's JSON (``eval.json`` → ``eval-trajectories.csv``)."""
    return json_path.with_name(f"{json_path.stem}-trajectories.csv")


def write_trajectories(path: Path, results: list[dict[str, Any]]) -> None:
    """``episode,step,x,y,yaw``, one row per pose, the start pose as step 0 (floats written exactly)."""
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(("episode", "step", "x", "y", "yaw"))
        for episode, result in enumerate(results):
            writer.writerows(
                (episode, step, repr(x), repr(y), repr(yaw)) for step, (x, y, yaw) in enumerate(result["poses"])
            )


def read_trajectories(path: Path) -> list[list[tuple[float, float, float]]]:
    """The poses of each episode of a trajectories CSV, plain or xz-compressed (``.csv.xz``, as kept runs
    hold them in git)."""
    episodes: list[list[tuple[float, float, float]]] = []
    with lzma.open(path, "rt", newline="") if path.suffix == ".xz" else path.open(newline="") as f:
        for row in csv.DictReader(f):
            if int(row["episode"]) == len(episodes):
                episodes.append([])
            episodes[-1].append((float(row["x"]), float(row["y"]), float(row["yaw"])))
    return episodes


PROCEDURAL = "procedural"  # the map argument for held-out procedural maps: episode i on test map i
VALIDATION = "validation"  # episode i on validation map i (seed 1000 + i): the maps choices are made on
GENERATED_SETS = {PROCEDURAL: ("test", TEST_SEEDS), VALIDATION: ("validation", VALIDATION_SEEDS)}


def map_blocks(map: str | Map, episodes: int) -> list[tuple[str | Map, int]]:
    """The maps an evaluation drives and how many episodes on each: ``procedural`` (``validation``) is one
    episode on each of the first ``episodes`` test (validation) maps, any other map all episodes."""
    if isinstance(map, str) and map in GENERATED_SETS:
        name, seeds = GENERATED_SETS[map]
        if episodes > len(seeds):
            raise ValueError(f"--map {map} has {len(seeds)} {name} maps; asked for {episodes} episodes")
        return [(generate(seed), 1) for seed in seeds[:episodes]]
    return [(map, episodes)]


def _run(
    driver: Driver,
    episodes: int,
    robots: int,
    seed: int,
    header: dict[str, Any],
    map: str | Map,
    **env_options: Any,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Drive ``episodes`` with ``driver`` on fleets of ``env_options`` over the maps of :func:`map_blocks`;
    the metrics (``header`` first, the episodes last) and each episode's result with its poses."""
    if episodes < 1 or robots < 1:
        raise ValueError(f"episodes and robots must be at least 1, got {episodes} and {robots}")
    results: list[dict[str, Any]] = []
    for world, count in map_blocks(map, episodes):
        fleet = RobotFleet(min(robots, count), world, render_mode="rgb_array", **env_options)
        driver.begin(len(fleet.envs))
        try:
            block = _drive(fleet, driver, count, seed + len(results))
        finally:  # a failing evaluation does not keep its GL contexts
            fleet.close()
        where = fleet.envs[0].world
        results += [{**r, "map": where.name, "map_width_m": where.width, "map_height_m": where.height} for r in block]
    max_steps = env_options["max_steps"]
    keys = ("reward", *EPISODE_METRICS, "map", "map_width_m", "map_height_m")
    per_episode = [{k: r[k] for k in keys} for r in results]
    metrics: dict[str, Any] = {
        **header,
        "map": map if isinstance(map, str) else map.name,
        "max_steps": max_steps,
        "random_start": env_options["random_start"],
        "reward_kind": env_options["reward"].kind,
        "episodes": episodes,
        "mean_reward": float(np.mean([r["reward"] for r in results])),
        "mean_distance": float(np.mean([r["path_m"] for r in results])),
        **summarize(per_episode, max_steps, SUCCESS_CELLS),
        "full_episode_rate": float(np.mean([not r["collided"] and r["steps"] >= max_steps for r in results])),
        "per_episode": per_episode,
    }
    return metrics, results


def _write(path: Path, metrics: dict[str, Any], results: list[dict[str, Any]]) -> None:
    """The metrics as JSON at ``path`` and the episodes' poses in the trajectories CSV beside it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_trajectories(trajectories_path(path), results)
    path.write_text(json.dumps(metrics, indent=2))


def evaluate(
    run_dir: Path,
    episodes: int = 20,
    greedy: bool = False,
    random_policy: bool = False,
    random_start: bool | None = None,
    seed: int = 12345,
    frame_sink: FrameSink | None = None,
    device: str = "cpu",
    write: bool = True,
    out_name: str | None = None,
    robots: int = EVAL_ROBOTS,
    map: str | Map | None = None,
    max_steps: int | None = None,
    reward: RewardConfig | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` with a run's network and return (and, if ``write``, write to ``run_dir/eval.json``,
    ``eval-random.json`` for the random policy, or ``run_dir/out_name``, with its trajectories CSV) the metrics.

    The run's map, step limit, start poses and reward are used unless ``map``, ``max_steps``,
    ``random_start`` or ``reward`` say otherwise (``map="procedural"``: episode i on held-out test map i). Up to
    ``robots`` episodes are driven at once as a :class:`RobotFleet` with one batched forward pass per step;
    episode ``i`` starts from ``reset(seed=seed + i)`` and samples its actions from its own generator, so
    its result does not depend on how many are driven together. ``random_policy`` drives with uniformly
    random actions instead of the network (the baseline). ``frame_sink(step, picture)`` receives the Fig. 4
    picture of every step of the first episode.
    """
    net, config = load_trained(run_dir, device=device)
    torch.set_num_threads(config.torch_threads)  # more threads than free cores make small batches crawl
    driver: Driver
    if random_policy:
        driver, policy = BaselineDriver(baseline("random")), "random"
    else:
        policy = "greedy" if greedy else "sampled"
        driver = NetworkDriver(net, greedy, config.model, frame_sink, device)
    name = out_name or (RANDOM_POLICY_EVAL_FILE if random_policy else EVAL_FILE)
    metrics, results = _run(
        driver,
        episodes,
        robots,
        seed,
        {"policy": policy, "model": config.model},
        map=map or config.map,
        sim=config.sim.model_copy(update={"randomize": RandomizationConfig()}),  # evaluated as the world is
        max_steps=max_steps or config.max_steps,
        random_start=config.random_start if random_start is None else random_start,
        reward=reward or config.reward,
    )
    if isinstance(driver, NetworkDriver):
        per_episode = metrics.pop("per_episode")
        metrics.update(driver.metrics(), per_episode=per_episode)
    if write:
        _write(run_dir / name, metrics, results)
    return metrics


def evaluate_baseline(
    name: str,
    out: Path | None,
    map: str | Map = "corridor",
    episodes: int = 20,
    random_start: bool = False,
    seed: int = 12345,
    max_steps: int = 2000,
    reward: RewardConfig | None = None,
    robots: int = EVAL_ROBOTS,
    out_name: str = EVAL_FILE,
) -> dict[str, Any]:
    """Drive ``episodes`` with the scripted baseline ``name`` (no run folder needed); the metrics in the form
    of :func:`evaluate`'s, written to ``out/eval.json`` (or ``out/out_name``) and the trajectories CSV beside
    it when ``out`` is given."""
    metrics, results = _run(
        BaselineDriver(baseline(name)),
        episodes,
        robots,
        seed,
        {"policy": name, "model": None},
        map=map,
        image_size=BASELINE_IMAGE_SIZE,
        max_steps=max_steps,
        random_start=random_start,
        reward=reward or RewardConfig(),
    )
    if out is not None:
        _write(out / out_name, metrics, results)
    return metrics
