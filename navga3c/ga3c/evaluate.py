"""``navga3c eval``: drive episodes with a trained checkpoint and measure what the paper reports —
reward and distance per episode, collisions — and how well the auxiliary heads predict depth and position.
The pictures of the first episode, in the form of the paper's Fig. 4, can go to a video (:class:`VideoSink`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import torch

from navga3c.envs.nav_env import NUM_ACTIONS, RobotFleet
from navga3c.envs.signals import POSITION_GRID
from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, CheckpointError, Checkpoints, load_into
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.link import OBSERVATION_KEYS
from navga3c.model.network import LSTMState, NavGA3CNet
from navga3c.prediction_view import prediction_frame

EVAL_ROBOTS = 10  # episodes driven at once, as one fleet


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
    config = TrainConfig.load(run_dir / "config.yaml")
    checkpoints = Checkpoints(run_dir / "checkpoints", config.keep_checkpoints)
    if checkpoint is None and not checkpoints.paths() and (run_dir / FINAL_WEIGHTS).is_file():
        checkpoint = run_dir / FINAL_WEIGHTS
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
    """One evaluation episode on one robot of the fleet: its index, its own action sampler, its reward."""

    index: int
    rng: np.random.Generator
    reward: float = 0.0


def _action(policy: str, probs: np.ndarray, rng: np.random.Generator) -> int:
    """One robot's action: uniform at random, the most likely, or sampled from the policy ``probs``."""
    if policy == "random":
        return int(rng.integers(NUM_ACTIONS))
    if policy == "greedy":
        return int(probs.argmax())
    return int(rng.choice(NUM_ACTIONS, p=probs / probs.sum()))


def _drive(
    fleet: RobotFleet,
    net: NavGA3CNet,
    config: TrainConfig,
    episodes: int,
    policy: str,
    seed: int,
    frame_sink: Callable[[int, np.ndarray], None] | None,
    device: str,
) -> tuple[list[dict[str, Any]], dict[str, list[float]]]:
    """Drive ``episodes`` on the fleet; return each episode's result in order and, per step, how well the
    heads guessed (``d1``/``d2``: share of depth cells right, ``p``: position right, ``grid``: cells off)."""
    envs = fleet.envs
    upcoming = iter(range(episodes))
    running: list[_Episode | None] = [None] * len(envs)
    observations: list[dict[str, np.ndarray]] = [{} for _ in envs]
    infos: list[dict[str, Any]] = [{} for _ in envs]
    state: LSTMState = net.initial_state(len(envs), device)

    def start_next(robot: int) -> None:
        """Start the next episode on ``robot``; with none left, park it at the start pose (stepped, unused)."""
        index = next(upcoming, None)
        observations[robot], infos[robot] = envs[robot].reset(seed=None if index is None else seed + index)
        for part in state:
            part[robot] = 0.0
        running[robot] = None if index is None else _Episode(index, np.random.default_rng([seed + index, 1]))

    for robot in range(len(envs)):
        start_next(robot)
    by_index: dict[int, dict[str, Any]] = {}
    hits: dict[str, list[float]] = {"d1": [], "d2": [], "p": [], "grid": []}
    while any(running):
        with torch.no_grad():  # not inference_mode: a robot's state rows are zeroed in place
            out, state = net(*batch_tensors(observations, device), state)
        probs = torch.softmax(out.logits[0], -1).double().cpu().numpy()
        depth_guesses = {
            head: logits[0].argmax(-1).cpu().numpy()
            for head, logits in (("d1", out.d1), ("d2", out.d2))
            if logits is not None
        }
        shown_depth = depth_guesses.get("d2", depth_guesses.get("d1"))  # the picture shows D2 where there is one
        position_probs = None if out.p is None else torch.softmax(out.p[0], -1).cpu().numpy()
        actions = []
        for robot, episode in enumerate(running):
            if episode is None:
                actions.append(0)
                continue
            info = infos[robot]
            true_depth = info["depth_label"]
            for head, guesses in depth_guesses.items():
                hits[head].append(float(np.mean(guesses[robot].reshape(true_depth.shape) == true_depth)))
            guess = None if position_probs is None else int(position_probs[robot].argmax())
            if guess is not None:
                hits["p"].append(float(guess == info["position_label"]))
                hits["grid"].append(_grid_distance(guess, info["position_label"]))
            if frame_sink is not None and episode.index == 0:
                env = envs[robot]
                caption = f"{config.model} | step {env.steps} | distance {info['distance']:.2f} m"
                frame_sink(
                    env.steps,
                    prediction_frame(
                        observations[robot]["rgb"],
                        env.render(guess),
                        true_depth,
                        None if shown_depth is None else shown_depth[robot].reshape(true_depth.shape),
                        None if position_probs is None else position_probs[robot],
                        caption,
                    ),
                )
            actions.append(_action(policy, probs[robot], episode.rng))
        for robot, (obs, reward, terminated, truncated, info) in enumerate(fleet.step(actions)):
            observations[robot], infos[robot] = obs, info
            episode = running[robot]
            if episode is not None:
                episode.reward += reward
                if terminated or truncated:
                    by_index[episode.index] = {
                        "reward": episode.reward,
                        "distance": info["distance"],
                        "steps": envs[robot].steps,
                        "collision": bool(info["collision"]),
                    }
            if terminated or truncated:
                start_next(robot)
    return [by_index[i] for i in range(episodes)], hits


def evaluate(
    run_dir: Path,
    episodes: int = 20,
    greedy: bool = False,
    random_policy: bool = False,
    random_start: bool | None = None,
    seed: int = 12345,
    frame_sink: Callable[[int, np.ndarray], None] | None = None,
    device: str = "cpu",
    write: bool = True,
    out_name: str | None = None,
    robots: int = EVAL_ROBOTS,
) -> dict[str, Any]:
    """Run ``episodes`` and return (and, if ``write``, write to ``run_dir/eval.json``, ``eval-random.json``
    for the random policy, or ``run_dir/out_name``) the metrics.

    Up to ``robots`` episodes are driven at once as a :class:`RobotFleet` with one batched forward pass per
    step; episode ``i`` starts from ``reset(seed=seed + i)`` and samples its actions from its own generator,
    so its result does not depend on how many are driven together. ``random_policy`` drives with uniformly
    random actions instead of the network (the baseline). ``frame_sink(step, picture)`` receives the Fig. 4
    picture of every step of the first episode.
    """
    if episodes < 1 or robots < 1:
        raise ValueError(f"episodes and robots must be at least 1, got {episodes} and {robots}")
    net, config = load_trained(run_dir, device=device)
    torch.set_num_threads(config.torch_threads)  # more threads than free cores make small batches crawl
    policy = "random" if random_policy else ("greedy" if greedy else "sampled")
    fleet = RobotFleet(
        min(robots, episodes),
        config.map,
        image_size=config.image_size,
        max_steps=config.max_steps,
        random_start=config.random_start if random_start is None else random_start,
        render_mode="rgb_array",
    )
    try:
        results, hits = _drive(fleet, net, config, episodes, policy, seed, frame_sink, device)
    finally:  # a failing evaluation does not keep its GL contexts
        fleet.close()
    metrics: dict[str, Any] = {
        "policy": policy,
        "model": config.model,
        "episodes": episodes,
        "mean_reward": float(np.mean([r["reward"] for r in results])),
        "mean_distance": float(np.mean([r["distance"] for r in results])),
        "mean_steps": float(np.mean([r["steps"] for r in results])),
        "collision_rate": float(np.mean([r["collision"] for r in results])),
        "full_episode_rate": float(np.mean([not r["collision"] and r["steps"] >= config.max_steps for r in results])),
    }
    if not random_policy:
        for head, name in (("d1", "d1_depth_accuracy"), ("d2", "d2_depth_accuracy"), ("p", "position_accuracy")):
            if hits[head]:
                metrics[name] = float(np.mean(hits[head]))
        if hits["grid"]:
            metrics["position_grid_distance"] = float(np.mean(hits["grid"]))
    metrics["per_episode"] = results
    if write:
        name = out_name or ("eval-random.json" if random_policy else "eval.json")
        (run_dir / name).write_text(json.dumps(metrics, indent=2))
    return metrics
