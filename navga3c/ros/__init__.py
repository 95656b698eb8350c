"""ROS 1 side of the paper's "OpenAI-Gym-Gazebo with ROS Multimaster" (§II-B, Fig. 2).

- :mod:`navga3c.ros.interface`: the Gazebo-turtlebot topics and services, and message ↔ array conversion;
- :mod:`navga3c.ros.sim_node`: the embedded simulator as a lock-step ROS node with that interface;
- :mod:`navga3c.ros.env`: :class:`~navga3c.ros.env.RosNavEnv`, the navigation task over those topics only;
- :mod:`navga3c.ros.processes`: ``rosmaster`` and node processes that never outlive their starter;
- :mod:`navga3c.ros.launcher`: one ``rosmaster`` and one simulator node per environment, supervised;
- :mod:`navga3c.ros.fleet`: the ``ros`` backend, an environment per robot that survives its simulator;
- :mod:`navga3c.ros.driving`: a policy driving a robot from live topics, over any middleware;
- :mod:`navga3c.ros.drive`: its ROS 1 drive node (a robot or the simulator node).

ROS 1 comes from Debian's packages (``scripts/setup.sh``), not from PyPI; :func:`require_ros` says so
clearly where they are missing. See ``docs/ros.md``.
"""

from __future__ import annotations

import importlib.util

# The port plan of ROS multimaster: robot n of a run gets its master on the first free port from
# DEFAULT_BASE_PORT + PORTS_PER_ROBOT · n (not ROS's 11311, which a user's roscore may hold).
DEFAULT_BASE_PORT = 11411
PORTS_PER_ROBOT = 10


def robot_base_port(robot: int, base_port: int = DEFAULT_BASE_PORT) -> int:
    """The first port tried for the master of robot number ``robot`` of a run."""
    return base_port + PORTS_PER_ROBOT * robot


class RosError(RuntimeError):
    """A ROS master, simulator node or topic that does not answer as it should; the message says which."""


def require_ros() -> None:
    """Raise a clear error if Debian's rospy is not importable from this interpreter."""
    if importlib.util.find_spec("rospy") is None:
        raise RosError(
            "rospy (ROS 1 from Debian) is not importable: run `bash scripts/setup.sh`, which installs "
            "python3-rospy and friends and links /usr/lib/python3/dist-packages into .venv"
        )
