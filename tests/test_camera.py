"""The headless camera: its GL context is its own, and a GL back end that cannot run headless is refused."""

import os
import subprocess
import sys

import numpy as np

from navga3c.envs.mujoco_env import MujocoNavEnv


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
