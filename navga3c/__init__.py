"""navga3c: mobile robot navigation from camera images with GA3C and supervised auxiliary tasks.

Importing the package registers the Gymnasium environments (``navga3c/Corridor-v0`` and one per shipped
map), the ``ros`` simulator backend (:mod:`navga3c.envs.fleets`) and the ``ray`` agent transport
(:mod:`navga3c.ga3c.launch`), and chooses headless rendering
defaults before MuJoCo is imported: ``MUJOCO_GL=egl`` and
``LP_NUM_THREADS=0`` (Mesa's llvmpipe draws in the calling thread), unless already set.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "0")

from navga3c.envs import register_envs  # noqa: E402
from navga3c.envs.fleets import register_backend  # noqa: E402
from navga3c.ga3c.launch import register_transport  # noqa: E402

register_envs()
register_backend("ros", "navga3c.ros.fleet:ros_fleet")  # imports rospy only when a ROS fleet is built
register_backend("ros2", "navga3c.ros2.fleet:ros2_fleet")  # imports Cyclone DDS only when a ROS 2 fleet is built
register_transport("ray", "navga3c.cluster.agents:ray_agents")  # imports Ray only when a run uses it

__version__ = "0.1.0"
