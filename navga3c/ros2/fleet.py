"""The ``ros2`` simulator backend: :class:`ManagedRos2Env`, what an agent process uses, is a
:class:`~navga3c.ros2.env.Ros2NavEnv` on its own :class:`~navga3c.ros2.launcher.Ros2Sim` (its own
``ROS_DOMAIN_ID``), replaced when the simulator dies (:class:`~navga3c.ros.supervised.SupervisedEnv`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym

from navga3c.envs.base import make_sim_config
from navga3c.envs.fleets import SeparateRobots
from navga3c.ros.supervised import SupervisedEnv, one_map
from navga3c.ros2 import DEFAULT_BASE_DOMAIN
from navga3c.ros2.env import Ros2NavEnv
from navga3c.ros2.interface import Ros2Topics
from navga3c.ros2.launcher import Ros2Sim
from navga3c.sim.maps import Map
from navga3c.sim.scene import SimConfig


class ManagedRos2Env(SupervisedEnv):
    """A :class:`~navga3c.ros2.env.Ros2NavEnv` on its own simulator on ``domain``, replaced when it dies.

    Keyword arguments: ``root`` (folder for the simulator's log; a temporary one by default), ``topics`` and
    ``timeout`` (seconds, every wait), and those of the navigation env (``sim``, ``image_size``, ``reward``,
    ``max_steps``, ``random_start``, ``render_mode``, ``task``).
    """

    def __init__(
        self,
        map: str | Path = "corridor",
        *,
        domain: int = DEFAULT_BASE_DOMAIN,
        root: Path | None = None,
        topics: Ros2Topics | None = None,
        timeout: float = 5.0,
        sim: SimConfig | dict[str, Any] | None = None,
        image_size: int | tuple[int, int] | None = None,
        **env_kwargs: Any,
    ) -> None:
        config = make_sim_config(sim, image_size)
        self.ros2 = Ros2Sim(domain, map, config, topics, root, timeout=max(timeout, 10.0))
        try:
            env = Ros2NavEnv(
                map, domain=domain, topics=topics, timeout=timeout, watchdog=self.ros2.check, sim=config, **env_kwargs
            )
        except BaseException:
            self.ros2.close()
            raise
        super().__init__(env, self.ros2, f"ROS_DOMAIN_ID {domain}")


def ros2_fleet(robots: int, first: int, map: str | Path | Map, **env_options: Any) -> SeparateRobots:
    """The ``ros2`` simulator backend (:mod:`navga3c.envs.fleets`): robot ``n`` of a run is a simulator on
    ``ROS_DOMAIN_ID`` ``DEFAULT_BASE_DOMAIN + n``, restarted if it dies.

    :raises ValueError: ``map`` is not one map's name or file (a simulator process loads its map by name)
    """
    name = one_map(map, "ros2")
    envs: list[gym.Env] = []
    try:
        for robot in range(first, first + robots):
            envs.append(ManagedRos2Env(name, domain=DEFAULT_BASE_DOMAIN + robot, **env_options))
    except BaseException:
        for env in envs:
            env.close()
        raise
    return SeparateRobots(envs)
