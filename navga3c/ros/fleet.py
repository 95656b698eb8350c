"""The ``ros`` simulator backend: :class:`ManagedRosEnv`, what an agent process uses, is a
:class:`~navga3c.ros.env.RosNavEnv` on its own :class:`~navga3c.ros.launcher.RosSim`. When the master or
the simulator dies (noticed by the env's watchdog or a timeout), the step that failed ends the episode as
truncated (``info["ros_error"]`` says why), and the next ``reset()`` starts a fresh master on the same port
(rospy cannot change masters within a process) and a fresh simulator node, reconnects, and training goes on.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import gymnasium as gym

from navga3c.envs.base import make_sim_config
from navga3c.envs.fleets import SeparateRobots
from navga3c.ros import DEFAULT_BASE_PORT, RosError, robot_base_port
from navga3c.ros.env import RosNavEnv
from navga3c.ros.interface import Topics
from navga3c.ros.launcher import RosSim
from navga3c.sim.map_sources import procedural_families
from navga3c.sim.maps import Map
from navga3c.sim.scene import SimConfig

log = logging.getLogger(__name__)


class ManagedRosEnv(gym.Wrapper):
    """A :class:`~navga3c.ros.env.RosNavEnv` on its own master and simulator, replaced when they die.

    Keyword arguments: ``base_port``, ``root`` (folder for ROS homes and logs; a temporary one by
    default), ``topics`` and ``timeout`` (seconds, every wait), and those of the navigation env
    (``sim``, ``image_size``, ``reward``, ``max_steps``, ``random_start``, ``render_mode``).
    ``restarts`` counts the recoveries.
    """

    def __init__(
        self,
        map: str | Path = "corridor",
        *,
        base_port: int = DEFAULT_BASE_PORT,
        root: Path | None = None,
        topics: Topics | None = None,
        timeout: float = 5.0,
        sim: SimConfig | dict[str, Any] | None = None,
        image_size: int | tuple[int, int] | None = None,
        **env_kwargs: Any,
    ) -> None:
        config = make_sim_config(sim, image_size)
        self.ros = RosSim(map, config, topics, base_port, root, timeout=max(timeout, 10.0))
        try:
            env = RosNavEnv(
                map,
                master_uri=self.ros.uri,
                topics=topics,
                timeout=timeout,
                watchdog=self.ros.check,
                home=self.ros.home,
                sim=config,
                **env_kwargs,
            )
        except BaseException:
            self.ros.close()
            raise
        super().__init__(env)
        self.restarts = 0
        self._failure: str | None = None
        self._last: tuple[Any, dict[str, Any]] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if self._failure is not None:
            self._recover()
        try:
            obs, info = self.env.reset(seed=seed, options=options)
        except RosError as err:
            self._failure = str(err)
            self._recover()
            obs, info = self.env.reset(seed=seed, options=options)
        self._last = obs, info
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._failure is not None:
            raise RuntimeError("the episode was truncated by a ROS failure: call reset()")
        try:
            self.ros.check()  # a dead master breaks nothing until the next connection: notice it now
            obs, reward, terminated, truncated, info = self.env.step(action)
        except RosError as err:
            if self._last is None:
                raise
            self._failure = str(err)
            log.warning("ROS environment on %s failed, episode truncated: %s", self.ros.uri, err)
            obs, info = self._last
            return obs, 0.0, False, True, {**info, "ros_error": self._failure}
        self._last = obs, info
        return obs, float(reward), terminated, truncated, info

    def _recover(self) -> None:
        log.warning("restarting the ROS master and simulator on %s after: %s", self.ros.uri, self._failure)
        self.ros.restart()
        env = self.env.unwrapped
        assert isinstance(env, RosNavEnv)
        env.connect()
        self.restarts += 1
        self._failure = None

    def close(self) -> None:
        try:
            self.env.close()
        finally:
            self.ros.close()


def ros_fleet(robots: int, first: int, map: str | Path | Map, **env_options: Any) -> SeparateRobots:
    """The ``ros`` simulator backend (:mod:`navga3c.envs.fleets`): robots ``first`` … each a simulator behind
    its own ROS master (the paper's ROS multimaster), each restarted on a fresh master if it dies.

    :raises ValueError: ``map`` is not one map's name or file (a simulator node loads its map by name)
    """
    if not isinstance(map, str | Path):
        raise ValueError(f"the ros backend loads a map by name or file, not a map object ({map.name!r})")
    map = str(map)
    if "," in map or procedural_families(map) is not None or Path(map).is_dir():
        raise ValueError(f"the ros backend drives one map, not {map!r}")
    ports = [robot_base_port(first + i) for i in range(robots)]
    return SeparateRobots([ManagedRosEnv(map, base_port=port, **env_options) for port in ports])
