"""The embedded robot simulator: MuJoCo physics, RGB-D camera, lidar, pose and collisions (paper §II-B).

It stands in for the paper's Gazebo turtlebot: a round base commanded by forward and angular velocity,
a forward RGB camera with depth, a lidar whose rays span the camera's field of view, and contact-based
collision with walls. Same map, config, start pose and commands give bit-identical outputs.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from navga3c.sim.camera import DepthCamera
from navga3c.sim.maps import Map
from navga3c.sim.scene import CAMERA, ROBOT_BODY, ROBOT_GEOM, WALL_GROUP, SimConfig, scene_xml


class Simulator:
    """One robot in one map. Units: metres, radians, seconds; yaw 0 faces +x, counter-clockwise.

    ``tiles`` > 1 gives the camera room for that many robots; ``share`` is such a simulator of the same map
    and config whose model and camera this one uses, with its own state (:class:`RobotFleet`). A camera
    made for one map's model renders that model only: its context keeps the model's materials.
    """

    def __init__(
        self, world: Map, config: SimConfig | None = None, tiles: int = 1, share: Simulator | None = None
    ) -> None:
        self.world = world
        self.config = config or SimConfig()
        xml = scene_xml(world, self.config)
        if share is not None and scene_xml(share.world, share.config) != xml:
            raise ValueError("robots that share a model need the same map and simulator config")
        self.model: mujoco.MjModel = share.model if share else mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._robot_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        self._robot_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, ROBOT_GEOM)
        self._substeps = max(1, round(self.config.control_period / self.config.physics_timestep))
        cfg = self.config
        self.lidar_angles = np.linspace(-math.radians(cfg.fov_deg) / 2, math.radians(cfg.fov_deg) / 2, cfg.lidar_rays)
        self._ray_geoms = np.zeros(cfg.lidar_rays, dtype=np.int32)
        self._ray_dists = np.zeros(cfg.lidar_rays, dtype=np.float64)
        self._ray_dirs = np.zeros((cfg.lidar_rays, 3), dtype=np.float64)
        self._group_mask = np.zeros(6, dtype=np.uint8)
        self._group_mask[WALL_GROUP] = 1
        self._owns_camera = share is None
        self.camera: DepthCamera = (
            share.camera
            if share
            else DepthCamera(self.model, CAMERA, cfg.image_width, cfg.image_height, cfg.max_depth, tiles)
        )
        self.reset(world.start_pose)

    def reset(self, pose: tuple[float, float, float]) -> None:
        """Place the robot at (x, y, yaw), at rest."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = pose
        mujoco.mj_forward(self.model, self.data)

    def step(self, linear: float, angular: float) -> bool:
        """Drive with body-frame velocities for one control period; True if the robot touched a wall."""
        data = self.data
        for _ in range(self._substeps):
            yaw = data.qpos[2]
            data.ctrl[0] = linear * math.cos(yaw)
            data.ctrl[1] = linear * math.sin(yaw)
            data.ctrl[2] = angular
            mujoco.mj_step(self.model, data)
            if self.in_collision():
                return True
        return False

    def in_collision(self) -> bool:
        """Whether any contact involves the robot base (the floor has no collision, so only walls)."""
        ncon = self.data.ncon
        return ncon > 0 and bool(np.any(self.data.contact.geom[:ncon] == self._robot_geom))

    @property
    def pose(self) -> np.ndarray:
        """(x, y, yaw) with yaw wrapped to (-π, π]."""
        x, y, yaw = self.data.qpos
        return np.array([x, y, math.remainder(yaw, math.tau)])

    @property
    def velocity(self) -> np.ndarray:
        """(forward, angular) body-frame velocity."""
        vx, vy, wz = self.data.qvel
        yaw = self.data.qpos[2]
        return np.array([vx * math.cos(yaw) + vy * math.sin(yaw), wz])

    def lidar(self) -> np.ndarray:
        """Planar ranges at camera height over the camera's field of view, right to left (ROS LaserScan order).

        A ray that hits no wall within ``lidar_range`` reads ``lidar_range``.
        """
        x, y, yaw = self.data.qpos
        angles = yaw + self.lidar_angles
        self._ray_dirs[:, 0] = np.cos(angles)
        self._ray_dirs[:, 1] = np.sin(angles)
        origin = np.array([x, y, self.config.camera_height])
        mujoco.mj_multiRay(
            self.model,
            self.data,
            origin,
            self._ray_dirs.reshape(-1),
            self._group_mask,
            True,
            self._robot_body,
            self._ray_geoms,
            self._ray_dists,
            None,
            self.config.lidar_rays,
            self.config.lidar_range,
        )
        ranges = self._ray_dists.copy()
        ranges[(self._ray_geoms < 0) | (ranges > self.config.lidar_range)] = self.config.lidar_range
        return ranges

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """Camera RGB (uint8 H×W×3) and z-depth in metres (float32 H×W, ``max_depth`` where nothing is seen)."""
        return self.camera.render(self.data)

    def close(self) -> None:
        if self._owns_camera:
            self.camera.close()
