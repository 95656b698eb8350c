"""MuJoCo scene for a map: floor, coloured walls and the robot with its forward camera (paper §II-B, Fig. 3).

The robot is a planar base (x, y slides and a yaw hinge) driven by velocity actuators: a differential
drive's unicycle kinematics without wheel slip. Walls are in geom group 1 so the lidar sees only them.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from navga3c.sim.maps import Map
from navga3c.sim.randomization import RandomizationConfig

WALL_GROUP = 1
ROBOT_BODY = "robot"
ROBOT_GEOM = "robot_base"
CAMERA = "eye"
# The floor plane is drawn as a grid of quads this far apart. Under the headlight (no specular, no point
# lights) the grid changes no colour, only rounding: 2 m instead of 0.1 m draws 400 times fewer quads and
# halves the camera's cost on llvmpipe, with images within 1 of 255 in under 0.5% of pixels.
FLOOR_GRID_M = 2.0
# For the same reason the walls' faces are drawn as one quad each (``numquads``, MuJoCo's default is 4):
# 35-60% off an image on mazes and procedural maps.


class SimConfig(BaseModel):
    """Simulator settings; the paper gives none of these, so each is a documented choice."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    image_width: int = Field(84, ge=16, le=512, description="camera image width in pixels")
    image_height: int = Field(84, ge=16, le=512, description="camera image height in pixels")
    fov_deg: float = Field(90.0, gt=10, lt=170, description="horizontal field of view of camera and lidar")
    lidar_rays: int = Field(64, ge=2, le=1024, description="lidar rays spread over the camera's field of view")
    lidar_range: float = Field(10.0, gt=0.1, description="lidar maximum range in metres")
    control_period: float = Field(0.1, gt=0, le=1.0, description="seconds of simulated time per action")
    physics_timestep: float = Field(0.01, gt=0, le=0.05, description="MuJoCo integration step in seconds")
    robot_radius: float = Field(0.15, gt=0.02, le=0.5, description="radius of the round robot base in metres")
    camera_height: float = Field(0.25, gt=0.02, description="camera and lidar height above the floor")
    camera_forward: float = Field(0.1, ge=0, description="camera offset ahead of the robot centre")
    max_depth: float = Field(10.0, gt=1, description="depth in metres read where nothing is nearer (sky)")
    randomize: RandomizationConfig = Field(
        default_factory=RandomizationConfig, description="domain randomization at every reset"
    )

    @property
    def fovy_deg(self) -> float:
        """MuJoCo's vertical field of view giving the configured horizontal one at this aspect ratio."""
        half = math.radians(self.fov_deg) / 2
        return math.degrees(2 * math.atan(math.tan(half) * self.image_height / self.image_width))


def scene_xml(world: Map, config: SimConfig) -> str:
    """The MJCF text of a map. The robot's joints are world x, y and yaw: its pose is its qpos."""
    materials = "\n".join(
        f'    <material name="wall_{ord(ch)}" rgba="{r:.3f} {g:.3f} {b:.3f} 1" specular="0.1"/>'
        for ch, (r, g, b) in world.legend.items()
    )
    h = world.wall_height
    walls = "\n".join(
        f'    <geom type="box" group="{WALL_GROUP}" material="wall_{ord(w.char)}" '
        f'pos="{(w.x0 + w.x1) / 2:.4f} {(w.y0 + w.y1) / 2:.4f} {h / 2:.4f}" '
        f'size="{(w.x1 - w.x0) / 2:.4f} {(w.y1 - w.y0) / 2:.4f} {h / 2:.4f}"/>'
        for w in world.wall_boxes()
    )
    radius = config.robot_radius
    extent = max(world.width, world.height)
    return f"""<mujoco model="navga3c-{world.name}">
  <compiler angle="radian"/>
  <option timestep="{config.physics_timestep}" integrator="implicitfast" gravity="0 0 0"/>
  <statistic extent="{extent:.3f}" center="{world.width / 2:.3f} {world.height / 2:.3f} 0"/>
  <visual>
    <quality offsamples="0" numquads="1"/>
    <global offwidth="{max(config.image_width, 64)}" offheight="{max(config.image_height, 64)}"/>
    <map znear="{0.01 / extent:.6f}" zfar="{5 * config.max_depth / extent:.6f}"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.82 0.90" rgb2="0.35 0.40 0.50"
             width="32" height="32"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.53 0.50" rgb2="0.42 0.40 0.38"
             width="64" height="64"/>
    <material name="floor" texture="floor" texrepeat="{world.width / 0.8:.2f} {world.height / 0.8:.2f}"/>
{materials}
  </asset>
  <worldbody>
    <geom name="floor" type="plane" pos="{world.width / 2:.4f} {world.height / 2:.4f} 0"
          size="{world.width / 2:.4f} {world.height / 2:.4f} {FLOOR_GRID_M}" material="floor"
          contype="0" conaffinity="0"/>
{walls}
    <body name="{ROBOT_BODY}">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom name="{ROBOT_GEOM}" type="cylinder" size="{radius} 0.08" pos="0 0 0.1" mass="5"
            rgba="0.2 0.2 0.2 1" group="2"/>
      <camera name="{CAMERA}" pos="{config.camera_forward} 0 {config.camera_height}" xyaxes="0 -1 0 0 0 1"
              fovy="{config.fovy_deg:.4f}"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="drive_x" joint="slide_x" kv="400" forcerange="-40 40"/>
    <velocity name="drive_y" joint="slide_y" kv="400" forcerange="-40 40"/>
    <velocity name="turn" joint="yaw" kv="5" forcerange="-5 5"/>
  </actuator>
</mujoco>
"""
