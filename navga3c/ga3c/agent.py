"""GA3C agent process: runs one environment, asks the predictors for actions, hands rollouts to the trainers.

The agent carries its LSTM state: it sends it with each prediction request, stores it at the start of
each rollout, and zeroes it when an episode ends. A rollout never spans two episodes: it is cut at the
episode end (DESIGN §4), so the trainers pad the short ones and mask the padding.
"""

from __future__ import annotations

import signal
from typing import Any

import gymnasium as gym
import numpy as np

from navga3c.envs.nav_env import CorridorEnv
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.link import AgentLink, EpisodeReport, Observation, Rollout, State
from navga3c.lifetime import die_with_parent
from navga3c.model import LSTM1_SIZE, LSTM2_SIZE


def zero_state() -> State:
    z1, z2 = np.zeros(LSTM1_SIZE, np.float32), np.zeros(LSTM2_SIZE, np.float32)
    return z1, z1.copy(), z2, z2.copy()


ROS_BASE_PORT, ROS_PORTS_PER_AGENT = 11411, 10


def make_env(config: TrainConfig, key: int) -> gym.Env:
    """The environment of agent ``key``: the embedded simulator, or a simulator behind its own ROS master
    (the paper's ROS multimaster), which is restarted on a fresh master if it dies."""
    options = {"image_size": config.image_size, "max_steps": config.max_steps, "random_start": config.random_start}
    if config.backend == "ros":
        from navga3c.ros.launcher import ManagedRosEnv  # imports rospy: only for the ROS backend

        return ManagedRosEnv(config.map, base_port=ROS_BASE_PORT + ROS_PORTS_PER_AGENT * key, **options)
    return CorridorEnv(config.map, **options)


class _RolloutBuffer:
    def __init__(self, initial_state: State) -> None:
        self.initial_state = initial_state
        self.steps: list[tuple[Observation, int, float, np.ndarray, int, int]] = []

    def add(self, obs: Observation, action: int, reward: float, info: dict[str, Any], version: int) -> None:
        self.steps.append((obs, action, reward, info["depth_label"].reshape(-1), info["position_label"], version))

    def build(self, bootstrap: float) -> Rollout:
        obs, actions, rewards, depth, position, versions = zip(*self.steps, strict=True)
        return Rollout(
            rgb=np.stack([o["rgb"] for o in obs]),
            prev_reward=np.stack([o["prev_reward"] for o in obs]),
            velocity=np.stack([o["velocity"] for o in obs]),
            prev_action=np.stack([o["prev_action"] for o in obs]),
            actions=np.array(actions, dtype=np.int64),
            rewards=np.array(rewards, dtype=np.float32),
            depth=np.stack(depth).astype(np.int64),
            position=np.array(position, dtype=np.int64),
            versions=np.array(versions, dtype=np.int64),
            initial_state=self.initial_state,
            bootstrap=float(bootstrap),
        )


def run_agent(key: int, seed: int, config: TrainConfig, link: AgentLink, stop: Any, server: int) -> None:
    """The agent's main loop, until ``stop`` is set (the entry point of the process the ``server`` pid started)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the server stops us
    die_with_parent(server)
    env = make_env(config, key)
    rng = np.random.default_rng(seed)
    try:
        _loop(env, rng, seed, config.unroll, link, stop, key)
    finally:
        link.close()
        env.close()


def _loop(env: gym.Env, rng: np.random.Generator, seed: int, unroll: int, link: AgentLink, stop: Any, key: int) -> None:
    obs, info = env.reset(seed=seed)
    state = zero_state()
    episode_reward, episode_length = 0.0, 0
    prediction = link.predict(obs, state, stop)
    while prediction is not None:
        buffer = _RolloutBuffer(state)
        ended = False
        for _ in range(unroll):
            probs = prediction.probs.astype(np.float64)
            action = int(rng.choice(len(probs), p=probs / probs.sum()))
            next_obs, reward, terminated, truncated, next_info = env.step(action)
            buffer.add(obs, action, reward, info, prediction.version)
            state, obs, info = prediction.state, next_obs, next_info
            episode_reward += reward
            episode_length += 1
            ended = terminated or truncated
            if ended:
                break
            prediction = link.predict(obs, state, stop)
            if prediction is None:
                return
        if ended and terminated:
            bootstrap = 0.0
        else:  # cut by the unroll length (prediction already made) or by the step limit (predict once more)
            if ended:
                prediction = link.predict(obs, state, stop)
                if prediction is None:
                    return
            bootstrap = prediction.value
        link.send_rollout(buffer.build(bootstrap))
        if ended:
            link.report_episode(
                EpisodeReport(key, episode_reward, episode_length, info["distance"], bool(info["collision"]))
            )
            obs, info = env.reset()
            state = zero_state()
            episode_reward, episode_length = 0.0, 0
            prediction = link.predict(obs, state, stop)
