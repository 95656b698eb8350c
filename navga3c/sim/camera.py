"""Headless RGB-D camera: one MuJoCo render pass gives the colour image and metric depth (paper §II-A).

The OpenGL back end is EGL unless ``MUJOCO_GL=osmesa`` asks for the software fallback (Debian's
``libosmesa6``); it must be chosen before the first render in a process. Multisampling is off in the scene
(it doubles the cost on Mesa's llvmpipe), and ``LP_NUM_THREADS=0`` (set by ``import navga3c``) makes
llvmpipe draw in the calling thread, which is faster when each process owns one environment.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

import mujoco
import numpy as np

GL_BACKENDS = ("egl", "osmesa")


def gl_backend() -> str:
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend not in GL_BACKENDS:
        raise RuntimeError(f"MUJOCO_GL={backend!r} is not a headless back end; use one of {', '.join(GL_BACKENDS)}")
    return backend


def make_gl_context(width: int, height: int) -> Any:
    """An offscreen OpenGL context of the chosen back end, with a clear error if none can be made."""
    backend = gl_backend()
    try:
        module = importlib.import_module(f"mujoco.{backend}")
        return module.GLContext(width, height)
    except Exception as err:
        hint = "install libosmesa6 and set MUJOCO_GL=osmesa" if backend == "egl" else "check libosmesa6"
        raise RuntimeError(f"cannot create a headless OpenGL context with {backend} ({err}); {hint}") from err


class DepthCamera:
    """Renders a fixed camera of a model into RGB (uint8, H×W×3) and z-depth in metres (float32, H×W)."""

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int, max_depth: float) -> None:
        self._model = model
        self._gl = make_gl_context(max(width, 64), max(height, 64))
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max(100, 2 * model.ngeom))
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self._camera.fixedcamid < 0:
            raise ValueError(f"model has no camera named {camera!r}")
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._zbuffer = np.empty((height, width), dtype=np.float32)
        # Reversed-Z depth buffer → metric depth, the same algebra as mujoco.Renderer.
        extent = model.stat.extent
        near, far = model.vis.map.znear * extent, model.vis.map.zfar * extent
        c = -(far + near) / (far - near)
        d = -2.0 * far * near / (far - near)
        self._c, self._d = -0.5 * c - 0.5, -0.5 * d
        self.max_depth = max_depth

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Colour image and depth (at most ``max_depth``) of the current state, top row first (fresh arrays)."""
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self._model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, self._zbuffer, self._rect, self._context)
        rgb = self._rgb[::-1].copy()
        depth = np.minimum(self._d / (self._zbuffer[::-1].astype(np.float64) + self._c), self.max_depth)
        return rgb, depth.astype(np.float32)

    def close(self) -> None:
        if self._gl is not None:
            self._context.free()
            self._gl.free()
            self._gl = None
