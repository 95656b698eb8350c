"""navga3c: mobile robot navigation from camera images with GA3C and supervised auxiliary tasks.

Importing the package registers the Gymnasium environments (``navga3c/Corridor-v0`` and one per shipped
map) and chooses headless rendering defaults before MuJoCo is imported: ``MUJOCO_GL=egl`` and
``LP_NUM_THREADS=0`` (Mesa's llvmpipe draws in the calling thread), unless already set.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "0")

from navga3c.envs import register_envs  # noqa: E402

register_envs()

__version__ = "0.1.0"
