"""Shared by the ROS 1 and ROS 2 parity tests: the same random rollout on two environments, compared step by
step (observations, labels, poses, scans, rewards, episode ends)."""

from __future__ import annotations

import math

import numpy as np
import pytest


def rollout(env, seed: int, steps: int) -> list[dict]:
    """Random actions of the env's task from ``seed``, resetting at episode ends; everything each step gave."""
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames = [{"obs": obs, "info": info, "depth": env.unwrapped.last_depth}]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        frames.append({"obs": obs, "info": info, "depth": env.unwrapped.last_depth, "reward": reward,
                       "ended": (terminated, truncated)})  # fmt: skip
        if terminated or truncated:
            env.reset()
    return frames


def assert_same_episodes(ros: list[dict], embedded: list[dict]) -> None:
    assert len(ros) == len(embedded)
    for k, (a, b) in enumerate(zip(ros, embedded, strict=True)):
        where = f"step {k}"
        for key in ("rgb", "velocity", "prev_action"):
            np.testing.assert_array_equal(a["obs"][key], b["obs"][key], err_msg=f"{where}: {key}")
        np.testing.assert_allclose(a["obs"]["prev_reward"], b["obs"]["prev_reward"], atol=1e-6, err_msg=where)
        np.testing.assert_array_equal(a["depth"], b["depth"], err_msg=f"{where}: depth image")
        np.testing.assert_array_equal(a["info"]["depth_label"], b["info"]["depth_label"], err_msg=where)
        assert a["info"]["position_label"] == b["info"]["position_label"], where
        assert a["info"]["collision"] == b["info"]["collision"], where
        np.testing.assert_array_equal(a["info"]["pose"][:2], b["info"]["pose"][:2], err_msg=f"{where}: x, y")
        assert math.remainder(a["info"]["pose"][2] - b["info"]["pose"][2], math.tau) == pytest.approx(0, abs=1e-12)
        # LaserScan carries float32 ranges: the embedded ranges, rounded to float32, exactly.
        np.testing.assert_array_equal(a["info"]["lidar"], b["info"]["lidar"].astype(np.float32), err_msg=where)
        assert a["info"]["path_m"] == pytest.approx(b["info"]["path_m"], abs=1e-9), where
        if "reward" in b:
            assert a["reward"] == pytest.approx(b["reward"], abs=1e-6), where
            assert a["ended"] == b["ended"], where
