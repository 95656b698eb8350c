"""The paper's navigation task (§II-C) on the embedded MuJoCo simulator: :class:`MujocoNavEnv`, the
environment behind every ``navga3c/<Map>-v0`` id; the task itself is :class:`~navga3c.envs.base.NavEnvBase`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from navga3c.envs.base import NavEnvBase, Sensed
from navga3c.sim.map_sources import MapSource
from navga3c.sim.maps import Map
from navga3c.sim.randomization import Randomizer
from navga3c.sim.simulator import Simulator


class MujocoNavEnv(NavEnvBase):
    """The navigation task on the embedded MuJoCo simulator (registered as ``navga3c/<Map>-v0``).

    ``tiles`` and ``share`` let several robots of one map share one model and camera (see
    :class:`~navga3c.envs.fleets.RobotFleet`).
    """

    def __init__(
        self,
        map: str | Path | Map | MapSource = "corridor",
        tiles: int = 1,
        share: MujocoNavEnv | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(map, **kwargs)
        self.sim: Simulator = Simulator(self.world, self.sim_config, tiles=tiles, share=share.sim if share else None)
        self._randomizer = self._new_randomizer()

    def _new_randomizer(self) -> Randomizer | None:
        randomize = self.sim_config.randomize
        return Randomizer(self.sim.model, randomize) if randomize.enabled else None

    def _sense(self, collided: bool, images: tuple[np.ndarray, np.ndarray] | None = None) -> Sensed:
        rgb, depth = images if images is not None else self.sim.render()
        if self._randomizer is not None:
            rgb = self._randomizer.noisy(rgb, self.np_random)
        return Sensed(rgb, depth, self.sim.lidar(), self.sim.pose, self.sim.velocity, collided)

    def _place(self, pose: tuple[float, float, float]) -> Sensed:
        if self._randomizer is not None:
            self._randomizer.apply(self.np_random)
        self.sim.reset(pose)
        return self._sense(self.sim.in_collision())

    def _command(self, linear: float, angular: float) -> Sensed:
        return self._sense(self.sim.step(linear, angular))

    def _load(self, world: Map) -> None:
        config = self.sim.config
        self.sim.close()
        self.sim = Simulator(world, config)
        self._randomizer = self._new_randomizer()

    def close(self) -> None:
        self.sim.close()
