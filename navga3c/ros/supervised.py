"""An environment that survives its simulator: shared by the ``ros`` and ``ros2`` backends.

:class:`SupervisedEnv` wraps an environment that talks to a simulator process (over ROS 1 or ROS 2) and
that process's supervisor. When the simulator dies (noticed by the supervisor's check before each step, or
by a timeout), the step that failed ends the episode as truncated (``info["ros_error"]`` says why), and the
next ``reset()`` starts the simulator again, reconnects the environment, and training goes on. Imports
neither rospy nor DDS.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym

from navga3c.ros import RosError
from navga3c.sim.map_sources import procedural_families
from navga3c.sim.maps import Map

log = logging.getLogger(__name__)


class Supervisor(Protocol):
    """What supervises a simulator process (:class:`~navga3c.ros.launcher.RosSim`,
    :class:`~navga3c.ros2.launcher.Ros2Sim`)."""

    def check(self) -> None: ...
    def restart(self) -> None: ...
    def close(self) -> None: ...


class SupervisedEnv(gym.Wrapper):
    """``env`` (whose unwrapped env has ``connect()``) on the simulator ``supervisor`` runs, replaced when it
    dies (see the module docstring); ``where`` names it in logs. ``failures`` says why each restart was
    needed, oldest first."""

    def __init__(self, env: gym.Env, supervisor: Supervisor, where: str) -> None:
        super().__init__(env)
        self.supervisor, self.where = supervisor, where
        self.failures: list[str] = []
        self._failure: str | None = None
        self._last: tuple[Any, dict[str, Any]] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if self._failure is not None:
            self._recover(self._failure)
        try:
            obs, info = self.env.reset(seed=seed, options=options)
        except RosError as err:
            self._recover(str(err))
            obs, info = self.env.reset(seed=seed, options=options)
        self._last = obs, info
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._failure is not None:
            raise RuntimeError("the episode was truncated by a simulator failure: call reset()")
        try:
            self.supervisor.check()  # a dead simulator breaks nothing until the next message: notice it now
            obs, reward, terminated, truncated, info = self.env.step(action)
        except RosError as err:
            if self._last is None:
                raise
            self._failure = str(err)
            log.warning("simulator on %s failed, episode truncated: %s", self.where, err)
            obs, info = self._last
            return obs, 0.0, False, True, {**info, "ros_error": self._failure}
        self._last = obs, info
        return obs, float(reward), terminated, truncated, info

    def _recover(self, failure: str) -> None:
        log.warning("restarting the simulator on %s after: %s", self.where, failure)
        self.supervisor.restart()
        self.env.unwrapped.connect()  # type: ignore[attr-defined]
        self.failures.append(failure)
        self._failure = None

    @property
    def restarts(self) -> int:
        """How often the simulator was started again."""
        return len(self.failures)

    def close(self) -> None:
        try:
            self.env.close()
        finally:
            self.supervisor.close()


def one_map(map: str | Path | Map, backend: str) -> str:
    """The name or file of the one map a simulator process loads.

    :raises ValueError: ``map`` is a map object, a list, a folder or procedural maps
    """
    if not isinstance(map, str | Path):
        raise ValueError(f"the {backend} backend loads a map by name or file, not a map object ({map.name!r})")
    map = str(map)
    if "," in map or procedural_families(map) is not None or Path(map).is_dir():
        raise ValueError(f"the {backend} backend drives one map, not {map!r}")
    return map
