"""``navga3c eval``: drive episodes with a trained checkpoint and measure what the paper reports —
reward and distance per episode, collisions — and how well the auxiliary heads predict depth and position.
Optionally writes a video of the first episode in the form of the paper's Fig. 4.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import torch

from navga3c.envs.nav_env import NUM_ACTIONS, CorridorEnv
from navga3c.envs.signals import POSITION_GRID
from navga3c.ga3c.checkpoint import CheckpointError, Checkpoints, load_into
from navga3c.ga3c.config import TrainConfig
from navga3c.model.network import LSTMState, NavGA3CNet
from navga3c.prediction_view import prediction_frame


def load_trained(run_dir: Path, checkpoint: Path | None = None, device: str = "cpu") -> tuple[NavGA3CNet, TrainConfig]:
    """The network of a run (its latest checkpoint unless one is named) and the run's config."""
    if not run_dir.is_dir():
        raise CheckpointError(f"{run_dir}: no such run folder")
    config = TrainConfig.load(run_dir / "config.yaml")
    path = checkpoint or Checkpoints(run_dir / "checkpoints", config.keep_checkpoints).latest()
    net = NavGA3CNet(config.image_size, config.image_size, aux=config.aux).to(device)
    load_into(net, path, device)
    net.eval()
    return net, config


def _tensors(obs: dict[str, np.ndarray], device: str) -> list[torch.Tensor]:
    keys = ("rgb", "prev_reward", "velocity", "prev_action")
    return [torch.from_numpy(np.asarray(obs[k]))[None, None].to(device) for k in keys]


def _grid_distance(a: int, b: int) -> float:
    (ra, ca), (rb, cb) = divmod(a, POSITION_GRID), divmod(b, POSITION_GRID)
    return math.hypot(ra - rb, ca - cb)


def evaluate(
    run_dir: Path,
    episodes: int = 20,
    greedy: bool = False,
    random_policy: bool = False,
    random_start: bool | None = None,
    seed: int = 12345,
    video: Path | None = None,
    device: str = "cpu",
) -> dict[str, Any]:
    """Run ``episodes`` and return (and write to ``run_dir/eval.json``) the metrics.

    ``random_policy`` drives with uniformly random actions instead of the network (the baseline).
    """
    net, config = load_trained(run_dir, device=device)
    env = CorridorEnv(
        config.map,
        image_size=config.image_size,
        max_steps=config.max_steps,
        random_start=config.random_start if random_start is None else random_start,
        render_mode="rgb_array",
    )
    rng = np.random.default_rng(seed)
    results: list[dict[str, Any]] = []
    hits: dict[str, list[float]] = {"d1": [], "d2": [], "p": [], "grid": []}
    frames: list[np.ndarray] = []
    for episode in range(episodes):
        obs, info = env.reset(seed=seed + episode)
        state: LSTMState = net.initial_state(1, device)
        total, done = 0.0, False
        while not done:
            with torch.inference_mode():
                out, state = net(*_tensors(obs, device), state)
            probs = torch.softmax(out.logits[0, 0], -1).double().cpu().numpy()
            true_depth = info["depth_label"]
            predicted_depth = None
            for head, logits in (("d1", out.d1), ("d2", out.d2)):
                if logits is not None:
                    predicted_depth = logits[0, 0].argmax(-1).cpu().numpy().reshape(true_depth.shape)
                    hits[head].append(float(np.mean(predicted_depth == true_depth)))
            position_probs = None if out.p is None else torch.softmax(out.p[0, 0], -1).cpu().numpy()
            guess = None if position_probs is None else int(position_probs.argmax())
            if guess is not None:
                hits["p"].append(float(guess == info["position_label"]))
                hits["grid"].append(_grid_distance(guess, info["position_label"]))
            if video is not None and episode == 0:
                caption = f"{config.model} | step {env.steps} | distance {info['distance']:.2f} m"
                frames.append(
                    prediction_frame(
                        obs["rgb"], env.render(guess), true_depth, predicted_depth, position_probs, caption
                    )
                )
            if random_policy:
                action = int(rng.integers(NUM_ACTIONS))
            elif greedy:
                action = int(probs.argmax())
            else:
                action = int(rng.choice(NUM_ACTIONS, p=probs / probs.sum()))
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        results.append(
            {"reward": total, "distance": info["distance"], "steps": env.steps, "collision": bool(info["collision"])}
        )
    env.close()
    metrics: dict[str, Any] = {
        "policy": "random" if random_policy else ("greedy" if greedy else "sampled"),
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
    name = "eval-random.json" if random_policy else "eval.json"
    (run_dir / name).write_text(json.dumps(metrics, indent=2))
    if frames and video is not None:
        video.parent.mkdir(parents=True, exist_ok=True)
        options = {"duration": 100, "loop": 0} if video.suffix == ".gif" else {"fps": 10}
        imageio.mimsave(video, frames, **options)
    return metrics
