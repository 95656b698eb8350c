"""The headless camera: its GL context is its own, its composited sky matches MuJoCo's skybox, and a GL back
end that cannot run headless is refused."""

import os
import subprocess
import sys

import mujoco
import numpy as np

from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.sim.scene import CAMERA


def test_closing_one_camera_leaves_the_others_of_the_process_intact():
    """Freeing a camera's MuJoCo context deletes GL objects by id in the current context: it must be its own."""
    other = MujocoNavEnv("maze", image_size=32)
    new = MujocoNavEnv("office", image_size=32)  # its camera's context is current now
    other.close()
    new.reset(seed=0)
    reference = MujocoNavEnv("office", image_size=32)
    reference.reset(seed=0)
    np.testing.assert_array_equal(new.sim.render()[0], reference.sim.render()[0])
    new.close()
    reference.close()


def test_a_gl_back_end_that_needs_a_display_is_refused_with_the_choices():
    code = "from navga3c.envs.mujoco_env import MujocoNavEnv; MujocoNavEnv('corridor', image_size=32)"
    env = {**os.environ, "MUJOCO_GL": "glfw"}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode != 0
    assert "MUJOCO_GL='glfw' is not a headless back end; use one of egl, osmesa" in result.stderr


def test_the_composited_sky_matches_mujocos_own_render_of_the_skybox():
    """Geoms are drawn exactly as MuJoCo's renderer draws them; the sky, composited where nothing was drawn,
    within 2 levels, under randomized camera pitch, field of view and light."""
    sim = {"randomize": {"enabled": True, "image_noise": 0.0}}
    env = MujocoNavEnv("maze", sim=sim, image_size=48, random_start=True)
    rng = np.random.default_rng(0)
    sky_seen = 0
    for episode in range(3):
        env.reset(seed=episode)
        reference = mujoco.Renderer(env.sim.model, 48, 48)
        for _ in range(10):
            env.step(int(rng.integers(env.action_space.n)))
            rgb, depth = env.sim.render()
            reference.update_scene(env.sim.data, CAMERA)
            difference = np.abs(rgb.astype(int) - reference.render()).max(axis=2)
            sky = depth >= env.sim.config.max_depth
            sky_seen += int(sky.sum())
            assert difference[~sky].max() == 0
            assert difference.max() <= 2
        reference.close()
    env.close()
    assert sky_seen > 0
