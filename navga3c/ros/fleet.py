"""The ``ros`` simulator backend: :class:`ManagedRosEnv`, what an agent process uses, is a
:class:`~navga3c.ros.env.RosNavEnv` on its own :class:`~navga3c.ros.launcher.RosSim`, replaced when the
master or the simulator dies (:class:`~navga3c.ros.supervised.SupervisedEnv`; the next ``reset()`` starts a
fresh master on the same port, since rospy cannot change masters within a process, and a fresh node).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navga3c.envs.base import make_sim_config
from navga3c.envs.fleets import SeparateRobots
from navga3c.ros import DEFAULT_BASE_PORT, robot_base_port
from navga3c.ros.env import RosNavEnv
from navga3c.ros.interface import Topics
from navga3c.ros.launcher import RosSim
from navga3c.ros.supervised import SupervisedEnv, one_map
from navga3c.sim.maps import Map
from navga3c.sim.scene import SimConfig


class ManagedRosEnv(SupervisedEnv):
    """A :class:`~navga3c.ros.env.RosNavEnv` on its own master and simulator, replaced when they die.

    Keyword arguments: ``base_port``, ``root`` (folder for ROS homes and logs; a temporary one by
    default), ``topics`` and ``timeout`` (seconds, every wait), and those of the navigation env
    (``sim``, ``image_size``, ``reward``, ``max_steps``, ``random_start``, ``render_mode``).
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
        super().__init__(env, self.ros, self.ros.uri)


def ros_fleet(robots: int, first: int, map: str | Path | Map, **env_options: Any) -> SeparateRobots:
    """The ``ros`` simulator backend (:mod:`navga3c.envs.fleets`): robots ``first`` … each a simulator behind
    its own ROS master (the paper's ROS multimaster), each restarted on a fresh master if it dies.

    :raises ValueError: ``map`` is not one map's name or file (a simulator node loads its map by name)
    """
    name = one_map(map, "ros")
    ports = [robot_base_port(first + i) for i in range(robots)]
    return SeparateRobots([ManagedRosEnv(name, base_port=port, **env_options) for port in ports])
