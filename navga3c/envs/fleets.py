"""Where an agent's robots come from: simulator backends, each building a fleet of robots.

A :class:`Fleet` is what an agent process steps: its robots' environments (``envs``, each reset on its
own) and one :meth:`Fleet.step` for all of them. A backend is a function that builds a fleet for
``robots`` robots numbered ``first``, ``first + 1``, ... (numbers unique in a run) on a map, with the
environment options of the run. ``embedded`` is the MuJoCo simulator in the agent's process
(:class:`~navga3c.envs.nav_env.RobotFleet`: one render pass for all robots); other backends register
themselves with :func:`register_backend`, by a ``"module:function"`` reference when building their fleet
needs imports (rospy) that only they may pay for. ``ros`` (:func:`navga3c.ros.launcher.ros_fleet`) is
registered by ``import navga3c``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import gymnasium as gym

from navga3c.envs.nav_env import RobotFleet, StepResult


class Fleet(Protocol):
    @property
    def envs(self) -> Sequence[gym.Env]:
        """Robot i's own environment (reset it there)."""

    def step(self, actions: list[int]) -> list[StepResult]: ...

    def close(self) -> None: ...


FleetFactory = Callable[..., Fleet]  # (robots, first, map, **env_options) → Fleet


def embedded_fleet(robots: int, first: int, map: str, **env_options: Any) -> Fleet:
    return RobotFleet(robots, map, **env_options)


_BACKENDS: dict[str, FleetFactory | str] = {"embedded": embedded_fleet}


def register_backend(name: str, factory: FleetFactory | str) -> None:
    """Make ``name`` a backend: a factory, or ``"module:function"`` imported when a fleet is first built."""
    _BACKENDS[name] = factory


def backends() -> list[str]:
    return list(_BACKENDS)


def make_fleet(backend: str, robots: int, first: int, map: str, **env_options: Any) -> Fleet:
    """The robots ``first`` … ``first + robots - 1`` of a run on ``backend``."""
    try:
        factory = _BACKENDS[backend]
    except KeyError:
        raise ValueError(f"unknown simulator backend {backend!r}: choose one of {', '.join(_BACKENDS)}") from None
    if isinstance(factory, str):
        module, _, function = factory.partition(":")
        factory = getattr(importlib.import_module(module), function)
        _BACKENDS[backend] = factory
    return factory(robots, first, map, **env_options)
