"""The lock-step simulator behind both simulator nodes (ROS 1 :mod:`navga3c.ros.sim_node`, ROS 2
:mod:`navga3c.ros2.sim_node`): each command drives the robot for one control period of simulated time, each
placement puts it at rest, and either answers with one :class:`Frame`, everything one set of sensor messages
carries, under one stamp. The clock never runs backwards: a placement also takes one control period.
Imports neither rospy nor DDS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navga3c.sim.maps import load_map
from navga3c.sim.scene import SimConfig
from navga3c.sim.simulator import Simulator


@dataclass(frozen=True)
class Frame:
    """One control period's sensor readings: the stamp (ns of simulated time) and what is published under it."""

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray
    ranges: np.ndarray
    fov: float
    pose: np.ndarray
    velocity: np.ndarray
    collided: bool


class LockstepSim:
    """The embedded simulator on map ``map``, a frame per command (see the module docstring)."""

    def __init__(self, map: str, config: SimConfig) -> None:
        self.world = load_map(map)
        self.config = config
        self.sim = Simulator(self.world, config)
        self._period_ns = round(config.control_period * 1e9)
        self._time_ns = 0

    def drive(self, linear: float, angular: float) -> Frame:
        return self._frame(self.sim.step(linear, angular))

    def place(self, pose: tuple[float, float, float]) -> Frame:
        self.sim.reset(pose)
        return self._frame(self.sim.in_collision())

    def _frame(self, collided: bool) -> Frame:
        self._time_ns += self._period_ns
        rgb, depth = self.sim.render()
        fov = float(self.sim.lidar_angles[-1] - self.sim.lidar_angles[0])
        sim = self.sim
        return Frame(self._time_ns, rgb, depth, sim.lidar(), fov, sim.pose.copy(), sim.velocity.copy(), collided)

    def close(self) -> None:
        self.sim.close()
