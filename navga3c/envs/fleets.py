"""Where an agent's robots come from: simulator backends, each building a fleet of robots.

A :class:`Fleet` is what an agent process steps: its robots' environments (``envs``, each reset on its
own) and one :meth:`Fleet.step` for all of them. A backend is a function that builds a fleet for
``robots`` robots numbered ``first``, ``first + 1``, ... (numbers unique in a run) on a map, with the
environment options of the run. ``embedded`` is the MuJoCo simulator in the agent's process
(:class:`RobotFleet`: one render pass for all robots); other backends register
themselves with :func:`register_backend`, by a ``"module:function"`` reference when building their fleet
needs imports (rospy) that only they may pay for. ``ros`` (:func:`navga3c.ros.fleet.ros_fleet`) is
registered by ``import navga3c``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.registry import Registry
from navga3c.sim.map_sources import MapSource
from navga3c.sim.maps import Map

StepResult = tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]


class RobotFleet:
    """Several robots in one process, stepped together: physics robot by robot, then every camera in one
    render pass with one read-back (docs/architecture.md). Over a map distribution, or with domain
    randomization, each robot has a model and camera of its own (a camera renders one model only),
    rendered one by one. ``envs[i]`` is robot i's own environment (reset it there); :meth:`step` gives what
    ``env.step`` would, for every robot."""

    def __init__(self, robots: int, map: str | Path | Map | MapSource = "corridor", **kwargs: Any) -> None:
        first = MujocoNavEnv(map, tiles=robots, **kwargs)
        self._shared = first.maps.fixed and not first.sim_config.randomize.enabled
        if self._shared:
            self.envs = [first] + [MujocoNavEnv(first.maps, share=first, **kwargs) for _ in range(robots - 1)]
        else:
            self.envs = [first] + [MujocoNavEnv(first.maps, **kwargs) for _ in range(robots - 1)]

    def step(self, actions: list[int]) -> list[StepResult]:
        if len(actions) != len(self.envs):
            raise ValueError(f"expected {len(self.envs)} actions, one per robot, got {len(actions)}")
        checked = [env._check_action(a) for env, a in zip(self.envs, actions, strict=True)]
        collided = [env.sim.step(*env.task.velocities(a)) for env, a in zip(self.envs, checked, strict=True)]
        if self._shared:  # one model: every camera in one render pass
            images = self.envs[0].sim.camera.render_many([env.sim.data for env in self.envs])
        else:  # maps of their own: each robot its own camera
            images = [env.sim.render() for env in self.envs]
        return [
            env._complete_step(a, env._sense(c, image))
            for env, a, c, image in zip(self.envs, checked, collided, images, strict=True)
        ]

    def close(self) -> None:
        for env in reversed(self.envs):  # the first owns the camera
            env.close()


class SeparateRobots:
    """Several robots, each an environment of its own (any backend), stepped one after another."""

    def __init__(self, envs: list[gym.Env]) -> None:
        self.envs = envs

    def step(self, actions: list[int]) -> list[StepResult]:
        results = []
        for env, action in zip(self.envs, actions, strict=True):
            obs, reward, terminated, truncated, info = env.step(action)
            results.append((obs, float(reward), terminated, truncated, info))
        return results

    def close(self) -> None:
        for env in self.envs:
            env.close()


class Fleet(Protocol):
    @property
    def envs(self) -> Sequence[gym.Env]:
        """Robot i's own environment (reset it there)."""

    def step(self, actions: list[int]) -> list[StepResult]: ...

    def close(self) -> None: ...


FleetFactory = Callable[..., Fleet]  # (robots, first, map, **env_options) → Fleet
MapArgument = str | Path | Map | MapSource


def embedded_fleet(robots: int, first: int, map: MapArgument, **env_options: Any) -> Fleet:
    """Robots on the embedded MuJoCo simulator, in this process (:class:`RobotFleet`)."""
    return RobotFleet(robots, map, **env_options)


BACKENDS: Registry[FleetFactory] = Registry("simulator backend", {"embedded": embedded_fleet})


def register_backend(name: str, factory: FleetFactory | str) -> None:
    """Make ``name`` a simulator backend for training (``--backend``) and evaluation.

    :param name: the backend's name
    :param factory: ``factory(robots, first, map, **env_options)`` builds the fleet of robots ``first`` …
        ``first + robots - 1`` of a run (numbers unique in the run) on ``map`` with the environment's
        options (:class:`~navga3c.envs.base.NavEnvBase`'s); or ``"module:function"``, imported when a fleet
        is first built
    """
    BACKENDS.register(name, factory)


def backends() -> list[str]:
    return BACKENDS.names()


def make_fleet(backend: str, robots: int, first: int, map: MapArgument, **env_options: Any) -> Fleet:
    """The robots ``first`` … ``first + robots - 1`` of a run on ``backend``.

    :raises ValueError: no backend of that name
    """
    return BACKENDS.get(backend)(robots, first, map, **env_options)
