"""Gymnasium environments: one id per shipped map, ``navga3c/Corridor-v0`` being the default, and
``navga3c/PointNav-v0``, the PointNav task on procedural maps (:mod:`navga3c.envs.pointnav`)."""

from __future__ import annotations

import gymnasium as gym

from navga3c.sim.maps import shipped_maps

DEFAULT_ENV_ID = "navga3c/Corridor-v0"
POINTNAV_ENV_ID = "navga3c/PointNav-v0"


def env_id(map_name: str) -> str:
    """The Gymnasium id of a shipped map: ``corridor`` → ``navga3c/Corridor-v0``."""
    return f"navga3c/{map_name.capitalize()}-v0"


def register_envs() -> None:
    for name in shipped_maps():
        if env_id(name) not in gym.registry:
            gym.register(env_id(name), entry_point="navga3c.envs.mujoco_env:MujocoNavEnv", kwargs={"map": name})
    if POINTNAV_ENV_ID not in gym.registry:
        gym.register(
            POINTNAV_ENV_ID,
            entry_point="navga3c.envs.mujoco_env:MujocoNavEnv",
            kwargs={"map": "procedural", "task": "pointnav", "random_start": True, "max_steps": 1000},
        )
