"""NavGA3C side by side with Stable-Baselines3 RecurrentPPO on the same environment, cores and wall-clock time.

Both learn the default corridor task for ``--minutes`` each, one after the other on the whole machine:
navga3c's d2p with its default counts, and sb3-contrib's ``RecurrentPPO`` with ``CnnLstmPolicy`` and its
default hyperparameters, one environment per core (``SubprocVecEnv``), the CNN's feature size and the LSTM
size set to ours (256). SB3 sees only the camera image (``CnnLstmPolicy`` takes one image); our network
also gets the previous reward, velocity and action, as the paper's does.

Reported: frames/s of each over its whole run (every frame is trained on once by both), distance per
episode over the run (a plot against wall-clock minutes) and over the last 20 training episodes, and an
evaluation of each final policy on the same episodes (sampled actions, fixed start). Writes
``OUT/sb3.json``, ``OUT/sb3.png`` and both runs' ``episodes.csv``.

    python benchmarks/bench_sb3.py --minutes 30 --out benchmarks/results/sb3
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib
import numpy as np
from sb3_contrib import RecurrentPPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

from navga3c.bench.report import report
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.evaluation.evaluate import evaluate
from navga3c.experiments.plots import smooth
from navga3c.experiments.runs import read_episodes, read_seconds
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C
from navga3c.ga3c.stats import EPISODE_FIELDS

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EVAL_EPISODES, EVAL_SEED, LAST_EPISODES, SMOOTHING = 10, 12345, 20, 20


class ImageOnly(gym.ObservationWrapper):
    """The camera image alone, the one input ``CnnLstmPolicy`` takes."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        assert isinstance(env.observation_space, gym.spaces.Dict), "a navga3c env observes a dict"
        self.observation_space = env.observation_space["rgb"]

    def observation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return observation["rgb"]


def corridor_image_env(image_size: int = 84, max_steps: int = 2000) -> gym.Env:
    return ImageOnly(MujocoNavEnv("corridor", image_size=image_size, max_steps=max_steps))


class EpisodeLog(BaseCallback):
    """Writes one ``episodes.csv`` row per finished episode (navga3c's columns) and stops at the time limit."""

    def __init__(self, path: Path, seconds: float) -> None:
        super().__init__()
        self.path, self.limit = path, seconds
        self.started = time.monotonic()
        self.episodes = 0

    def _on_training_start(self) -> None:
        self._file = self.path.open("w", newline="")
        self._csv = csv.writer(self._file)
        self._csv.writerow(EPISODE_FIELDS)
        self._returns = np.zeros(self.training_env.num_envs)
        self._lengths = np.zeros(self.training_env.num_envs, dtype=int)

    def _on_step(self) -> bool:
        self._returns += self.locals["rewards"]
        self._lengths += 1
        for i in np.flatnonzero(self.locals["dones"]):
            info = self.locals["infos"][i]
            self.episodes += 1
            seconds = time.monotonic() - self.started
            row = (self.episodes, self.num_timesteps, f"{seconds:.1f}", int(i), f"{self._returns[i]:.4f}",
                   int(self._lengths[i]), f"{info['path_m']:.4f}", int(bool(info["collision"])))  # fmt: skip
            self._csv.writerow(row)
            self._returns[i], self._lengths[i] = 0.0, 0
        return time.monotonic() - self.started < self.limit

    def _on_training_end(self) -> None:
        self._file.close()


def run_sb3(out: Path, seconds: float, seed: int) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    cores = os.cpu_count() or 1
    envs = make_vec_env(corridor_image_env, n_envs=cores, seed=seed, vec_env_cls=SubprocVecEnv)
    model = RecurrentPPO(
        "CnnLstmPolicy",
        envs,
        seed=seed,
        device="cpu",
        policy_kwargs={"lstm_hidden_size": 256, "features_extractor_kwargs": {"features_dim": 256}},
    )
    log = EpisodeLog(out / "episodes.csv", seconds)
    started = time.monotonic()
    model.learn(total_timesteps=10**12, callback=log)
    elapsed = time.monotonic() - started
    envs.close()
    model.save(out / "model.zip")
    return {"frames": model.num_timesteps, "seconds": elapsed, "fps": model.num_timesteps / elapsed,
            "eval": evaluate_sb3(model)}  # fmt: skip


def evaluate_sb3(model: RecurrentPPO) -> dict[str, float]:
    """The same episodes as ``navga3c eval --episodes 10`` (seeds, fixed start), actions sampled from π."""
    env = corridor_image_env()
    distances, collisions = [], []
    for episode in range(EVAL_EPISODES):
        obs, info = env.reset(seed=EVAL_SEED + episode)
        state, start, done = None, np.ones(1, dtype=bool), False
        while not done:
            action, state = model.predict(obs[None], state=state, episode_start=start, deterministic=False)
            obs, _, terminated, truncated, info = env.step(int(action[0]))
            start[:] = False
            done = terminated or truncated
        distances.append(info["path_m"])
        collisions.append(bool(info["collision"]))
    env.close()
    return {"mean_distance": float(np.mean(distances)), "collision_rate": float(np.mean(collisions))}


def run_navga3c(out: Path, seconds: float, seed: int) -> dict[str, Any]:
    config = TrainConfig(seed=seed, time_limit=seconds, frames=10**12)
    ga3c = GA3C(config, out)
    started = time.monotonic()
    ga3c.run()
    elapsed = time.monotonic() - started
    metrics = evaluate(out, episodes=EVAL_EPISODES, seed=EVAL_SEED)
    return {
        "frames": ga3c.stats.frames,
        "seconds": elapsed,
        "fps": ga3c.stats.frames / elapsed,
        "policy_lag": ga3c.stats.summary().get("policy_lag", float("nan")),
        "counts": {k: getattr(config, k) for k in ("agents", "robots_per_agent", "predictors", "trainers")},
        "eval": {k: metrics[k] for k in ("mean_distance", "collision_rate")},
    }


def plot(runs: dict[str, Path], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, folder in runs.items():
        minutes, distance = read_seconds(folder) / 60, read_episodes(folder).distance
        dots = ax.plot(minutes, distance, ".", alpha=0.15)[0]
        label = f"{name} (trailing mean of {SMOOTHING} episodes)"
        ax.plot(minutes, smooth(distance, SMOOTHING), label=label, color=dots.get_color())
    ax.set_xlabel("wall-clock minutes (2 cores)")
    ax.set_ylabel("distance per episode (m)")
    ax.set_title("Corridor task, equal wall-clock time and cores")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="wall-clock minutes of each run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/sb3"))
    args = parser.parse_args()
    seconds = args.minutes * 60
    folders = {"navga3c d2p": args.out / "navga3c", "SB3 RecurrentPPO": args.out / "sb3"}
    results = {
        "navga3c d2p": run_navga3c(folders["navga3c d2p"], seconds, args.seed),
        "SB3 RecurrentPPO": run_sb3(folders["SB3 RecurrentPPO"], seconds, args.seed),
    }
    rows = []
    for name, result in results.items():
        distance = read_episodes(folders[name]).distance
        last = distance[-LAST_EPISODES:]
        rows.append({
            "system": name, "frames": int(result["frames"]), "minutes": result["seconds"] / 60, "fps": result["fps"],
            "episodes": len(distance), "distance_last_20": float(last.mean()) if len(last) else float("nan"),
            "eval_distance": result["eval"]["mean_distance"], "eval_collisions": result["eval"]["collision_rate"],
        })  # fmt: skip
    ours, theirs = rows
    summary = {
        "fps_ratio": ours["fps"] / theirs["fps"],
        "eval_distance_ratio": ours["eval_distance"] / max(theirs["eval_distance"], 1e-9),
        "navga3c": results["navga3c d2p"],
        "sb3": results["SB3 RecurrentPPO"],
    }
    plot(folders, args.out / "sb3.png")
    report("navga3c vs SB3 RecurrentPPO", rows, summary, args.out / "sb3.json")
    print(json.dumps({k: summary[k] for k in ("fps_ratio", "eval_distance_ratio")}))


if __name__ == "__main__":
    main()
