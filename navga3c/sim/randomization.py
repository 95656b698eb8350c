"""Domain randomization: each episode a robot sees its world a little differently, so that a policy learns
what does not change (walls, openings, depth) rather than one map's colours, light and camera.

Each kind is switched by its own setting (0 turns it off) and drawn from the environment's seeded random
generator at every reset:

- wall colours: every wall material's red, green and blue moved by up to ``wall_colour``;
- floor: its colour scaled by up to ± ``floor_tint``;
- light: the head light's ambient and diffuse intensity scaled by up to ± ``light``;
- camera: height ± ``camera_height`` metres, pitch ± ``camera_pitch_deg``, field of view ± ``fov_deg``
  (the lidar stays where it is: it is another sensor);
- image noise: Gaussian noise of ``image_noise`` levels (of 255) on every camera image.

The depth image, and so the depth labels, are those of the randomized camera; positions and the reward
do not change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field


class RandomizationConfig(BaseModel):
    """Ranges of the domain randomization; ``enabled`` switches all of it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = Field(False, description="randomize at every reset")
    wall_colour: float = Field(0.25, ge=0, le=1, description="largest change of each wall colour channel")
    floor_tint: float = Field(0.2, ge=0, le=1, description="largest relative change of the floor colour")
    light: float = Field(0.3, ge=0, le=1, description="largest relative change of the light intensity")
    camera_height: float = Field(0.03, ge=0, le=0.2, description="largest change of the camera height (m)")
    camera_pitch_deg: float = Field(4.0, ge=0, le=30, description="largest camera pitch (degrees)")
    fov_deg: float = Field(5.0, ge=0, le=30, description="largest change of the field of view (degrees)")
    image_noise: float = Field(3.0, ge=0, le=50, description="standard deviation of the image noise (levels)")


@dataclass
class _Nominal:
    mat_rgba: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    cam_pos: np.ndarray
    cam_quat: np.ndarray
    cam_fovy: np.ndarray


class Randomizer:
    """Applies a :class:`RandomizationConfig` to one robot's own model (the floor is material 0)."""

    def __init__(self, model: mujoco.MjModel, config: RandomizationConfig) -> None:
        self.model, self.config = model, config
        self._nominal = _Nominal(
            model.mat_rgba.copy(),
            model.vis.headlight.ambient.copy(),
            model.vis.headlight.diffuse.copy(),
            model.cam_pos.copy(),
            model.cam_quat.copy(),
            model.cam_fovy.copy(),
        )

    def apply(self, rng: np.random.Generator) -> None:
        """Draw new values from the nominal ones (call before the model's next forward pass)."""
        model, config, nominal = self.model, self.config, self._nominal
        rgba = nominal.mat_rgba.copy()
        rgba[1:, :3] = np.clip(rgba[1:, :3] + rng.uniform(-1, 1, (len(rgba) - 1, 3)) * config.wall_colour, 0, 1)
        rgba[0, :3] = np.clip(rgba[0, :3] * (1 + rng.uniform(-1, 1) * config.floor_tint), 0, 1)
        model.mat_rgba[:] = rgba
        scale = 1 + rng.uniform(-1, 1) * config.light
        model.vis.headlight.ambient[:] = np.clip(nominal.ambient * scale, 0, 1)
        model.vis.headlight.diffuse[:] = np.clip(nominal.diffuse * scale, 0, 1)
        model.cam_pos[:] = nominal.cam_pos
        model.cam_pos[:, 2] += rng.uniform(-1, 1) * config.camera_height
        pitch = math.radians(rng.uniform(-1, 1) * config.camera_pitch_deg)
        tilt = np.array([math.cos(pitch / 2), math.sin(pitch / 2), 0.0, 0.0])  # about the camera's x axis
        for i in range(model.ncam):
            mujoco.mju_mulQuat(model.cam_quat[i], nominal.cam_quat[i], tilt)
        model.cam_fovy[:] = nominal.cam_fovy + rng.uniform(-1, 1) * config.fov_deg

    def noisy(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``rgb`` plus Gaussian noise, rounded and clipped to 0..255 (float32 draws: half the cost of float64)."""
        if self.config.image_noise == 0:
            return rgb
        noisy = rng.standard_normal(rgb.shape, dtype=np.float32)
        noisy *= self.config.image_noise
        noisy += 0.5  # the cast to uint8 truncates: this rounds
        noisy += rgb
        return np.clip(noisy, 0, 255, out=noisy).astype(np.uint8)
