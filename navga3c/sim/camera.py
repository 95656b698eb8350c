"""Headless RGB-D camera: one MuJoCo render pass gives the colour image and metric depth (paper §II-A).

The OpenGL back end is EGL unless ``MUJOCO_GL=osmesa`` asks for the software fallback (Debian's
``libosmesa6``); it must be chosen before the first render in a process. Multisampling is off in the scene
(it doubles the cost on Mesa's llvmpipe), and ``LP_NUM_THREADS=0`` (set by ``import navga3c``) makes
llvmpipe draw in the calling thread, which is faster when each process owns one environment.

The skybox is not drawn with the scene: MuJoCo draws it over every pixel before the geoms, which costs
llvmpipe more than the floor and walls together. What it shows does not depend on where the robot is or
which way it faces (the gradient changes with elevation only, and the sky is infinitely far), so the
camera renders the sky alone once per camera setting (pitch, field of view, light) and copies it into
the pixels where no geom was drawn, those whose depth is the cleared far value. The images equal a
render with the skybox to within 2 levels of 255 (the cube texture's sampling), in sky pixels only.
"""

from __future__ import annotations

import importlib
import math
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
    """Renders a fixed camera of a model into RGB (uint8, H×W×3) and z-depth in metres (float32, H×W).

    With ``tiles`` > 1 it renders up to that many states of the same model (several robots in one map,
    each with its own ``MjData``) side by side into one offscreen buffer and reads them back in one call
    (:meth:`render_many`): one GL context, one read-back and one synchronisation for all of them.
    """

    def __init__(
        self, model: mujoco.MjModel, camera: str, width: int, height: int, max_depth: float, tiles: int = 1
    ) -> None:
        if tiles < 1:
            raise ValueError(f"tiles must be at least 1, got {tiles}")
        self._model = model
        self.tiles, self.width, self.height = tiles, width, height
        self._columns = math.ceil(math.sqrt(tiles))
        rows = math.ceil(tiles / self._columns)
        buffer_width, buffer_height = max(width * self._columns, 64), max(height * rows, 64)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, buffer_width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, buffer_height)
        self._gl = make_gl_context(buffer_width, buffer_height)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max(100, 2 * model.ngeom))
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self._camera.fixedcamid < 0:
            raise ValueError(f"model has no camera named {camera!r}")
        # Tile i sits in column i % columns, row i // columns, counted from the buffer's bottom-left corner.
        self._tiles = [
            mujoco.MjrRect((i % self._columns) * width, (i // self._columns) * height, width, height)
            for i in range(tiles)
        ]
        self._rgb = np.empty((rows * height, self._columns * width, 3), dtype=np.uint8)
        self._zbuffer = np.empty((rows * height, self._columns * width), dtype=np.float32)
        self._sky = np.empty_like(self._rgb)  # the sky alone, every tile alike, in OpenGL's row order
        self._sky_setting: bytes | None = None
        self._sky_data = mujoco.MjData(model)
        # Reversed-Z depth buffer → metric depth, the same algebra as mujoco.Renderer.
        extent = model.stat.extent
        near, far = model.vis.map.znear * extent, model.vis.map.zfar * extent
        c = -(far + near) / (far - near)
        d = -2.0 * far * near / (far - near)
        self._c, self._d = -0.5 * c - 0.5, -0.5 * d
        self.max_depth = max_depth

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Colour image and depth (at most ``max_depth``) of the current state, top row first (fresh arrays)."""
        return self.render_many([data])[0]

    def render_many(self, datas: list[mujoco.MjData]) -> list[tuple[np.ndarray, np.ndarray]]:
        """:meth:`render` for several states of the model, at most ``tiles``, with one read-back."""
        if not 1 <= len(datas) <= self.tiles:
            raise ValueError(f"can render 1 to {self.tiles} states at once, got {len(datas)}")
        self._gl.make_current()
        self._update_sky()
        for data, tile in zip(datas, self._tiles, strict=False):
            self._draw(data, tile)
        height = math.ceil(len(datas) / self._columns) * self.height  # whole rows: contiguous arrays
        rgb, zbuffer = self._rgb[:height], self._zbuffer[:height]
        mujoco.mjr_readPixels(rgb, zbuffer, mujoco.MjrRect(0, 0, rgb.shape[1], height), self._context)
        # Where the depth is still the cleared 0 nothing was drawn: the sky, copied pixel by pixel (as 3-byte
        # items: 40 µs for twelve 84 × 84 tiles against 1 ms channel by channel).
        np.copyto(self._rgb.view("V3")[:height, :, 0], self._sky.view("V3")[:height, :, 0], where=zbuffer == 0)
        rgb = rgb[::-1]  # OpenGL's rows start at the bottom
        depth = np.minimum(self._d / (zbuffer[::-1].astype(np.float64) + self._c), self.max_depth).astype(np.float32)
        images = []
        for tile in self._tiles[: len(datas)]:
            top = height - tile.bottom - tile.height
            rows, columns = slice(top, top + tile.height), slice(tile.left, tile.left + tile.width)
            images.append((rgb[rows, columns].copy(), depth[rows, columns].copy()))
        return images

    def _draw(self, data: mujoco.MjData, tile: mujoco.MjrRect) -> None:
        mujoco.mjv_updateScene(
            self._model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        mujoco.mjr_render(tile, self._scene, self._context)

    def _update_sky(self) -> None:
        """Render the sky alone if the camera's pitch, field of view or light has changed, from the model's
        initial pose: the sky's texture samples differ by a level or two with the heading, and every robot,
        whichever tile it has, sees the same sky."""
        model, camera = self._model, self._camera.fixedcamid
        setting = b"".join(
            np.asarray(value, dtype=np.float64).tobytes()
            for value in (
                model.cam_quat[camera],
                model.cam_fovy[camera],
                model.vis.headlight.ambient,
                model.vis.headlight.diffuse,
            )
        )
        if setting == self._sky_setting:
            return
        geoms = self._option.geomgroup.copy()
        self._option.geomgroup[:] = 0
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 1
        try:
            mujoco.mj_resetData(model, self._sky_data)
            mujoco.mj_forward(model, self._sky_data)
            self._draw(self._sky_data, self._tiles[0])
            sky = np.empty((self.height, self.width, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(sky, None, self._tiles[0], self._context)
        finally:
            self._option.geomgroup[:] = geoms
            self._scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        rows, columns = self._sky.shape[0] // self.height, self._columns
        self._sky[:] = np.tile(sky, (rows, columns, 1))  # every tile the first one's sky, pixel for pixel
        self._sky_setting = setting

    def close(self) -> None:
        if self._gl is not None:
            # mjr_freeContext deletes GL objects by id in the current context: it must be this camera's,
            # or another camera of the process would lose its textures and buffers.
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._gl = None
