"""ROS 2 without a ROS 2 installation: the project's topics as DDS topics (Eclipse Cyclone DDS, the DDS of
ROS 2's ``rmw_cyclonedds_cpp``), one ``ROS_DOMAIN_ID`` per simulator as ROS 2's form of the paper's ROS
multimaster (docs/ros2.md). Nothing here is imported unless ROS 2 is asked for.

- :mod:`navga3c.ros2.messages`: the ROS 2 Jazzy messages the project uses, as DDS types;
- :mod:`navga3c.ros2.dds`: participants on the loopback only, QoS, lock-step reading;
- :mod:`navga3c.ros2.interface`: topic names and arrays → messages;
- :mod:`navga3c.ros2.sim_node`: the embedded simulator as a lock-step ROS 2 participant (``navga3c ros2-sim``);
- :mod:`navga3c.ros2.env`: :class:`~navga3c.ros2.env.Ros2NavEnv`, the navigation task over those topics;
- :mod:`navga3c.ros2.launcher`: a supervised simulator process per domain, and the ``ros2`` backend;
- :mod:`navga3c.ros2.bag`: evaluation episodes written as rosbag2 (MCAP) bags.
"""

from __future__ import annotations

from navga3c.ros import RosError

DEFAULT_BASE_DOMAIN = 100  # robot n of a run: ROS_DOMAIN_ID 100 + n (ROS 2's default domain 0 stays the user's)


class DdsError(RosError):
    """A DDS domain, simulator or topic that does not answer as it should; the message says which."""
