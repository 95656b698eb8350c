"""The embedded simulator as a ROS node with a Gazebo turtlebot's interface (paper §II-B, Fig. 2).

Lock-step (:class:`~navga3c.ros.lockstep.LockstepSim`): each ``/cmd_vel`` Twist drives the robot for one
control period of simulated time, then one set of sensor messages goes out (camera RGB and depth, scan,
odometry, bumper, clock), all with the same stamp. ``/reset_pose`` (geometry_msgs/Pose2D) and the
``/reset_simulation`` service place the robot at rest (at that pose, or at the map's start) and publish one
set too. While ``/pause_physics`` is in force the latest command is held and is
executed at ``/unpause_physics``. Nothing is published without a command: a client waits for the set
newer than its command (:class:`navga3c.ros.env.RosNavEnv`). The sensor topics are latched: a client that
subscribes gets the latest set at once, and a set sent while its subscription is being set up is not lost.

All simulator work happens in the thread that calls :meth:`SimNode.spin` (the OpenGL context belongs to
it); ROS callbacks only queue requests. Run it with ``navga3c ros-sim`` or through the launcher, which
starts ``python -m navga3c.ros.sim_node SPEC_JSON``.
"""

from __future__ import annotations

import math
import os
import queue
import sys
import threading
from pathlib import Path
from typing import Any

import rospy
from geometry_msgs.msg import Pose2D, Twist
from nav_msgs.msg import Odometry
from pydantic import BaseModel, ConfigDict
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, LaserScan, Range
from std_srvs.srv import Empty, EmptyResponse

from navga3c.ros.fields import DEPTH_FRAME, RGB_FRAME
from navga3c.ros.interface import Topics, bumper_msg, image_msg, odom_msg, scan_msg, stamp_of
from navga3c.ros.lockstep import Frame, LockstepSim
from navga3c.ros.master import init_process_node
from navga3c.ros.sync import lockstep_publisher
from navga3c.sim.scene import SimConfig

NODE_NAME = "navga3c_sim"
READY_PARAM = f"/{NODE_NAME}/pid"  # set to the node's pid once all its topics and services are up
SERVICE_TIMEOUT = 10.0


class SimNodeSpec(BaseModel):
    """Everything a simulator node process needs (passed to it as JSON)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    master_uri: str
    map: str = "corridor"
    sim: SimConfig = SimConfig()
    topics: Topics = Topics()


class SimNode:
    """One simulator behind one ROS master (see the module docstring)."""

    def __init__(self, spec: SimNodeSpec) -> None:
        self.sim = LockstepSim(spec.map, spec.sim)
        self._requests: queue.Queue[tuple[str, Any, threading.Event | None]] = queue.Queue()
        self._paused = False
        self._held: tuple[float, float] | None = None
        t = spec.topics
        self._pub_clock = lockstep_publisher(t.clock, Clock)
        self._pub_rgb = lockstep_publisher(t.rgb, Image, latch=True)
        self._pub_depth = lockstep_publisher(t.depth, Image, latch=True)
        self._pub_scan = lockstep_publisher(t.scan, LaserScan, latch=True)
        self._pub_odom = lockstep_publisher(t.odom, Odometry, latch=True)
        self._pub_bumper = lockstep_publisher(t.bumper, Range, latch=True) if t.bumper else None
        self._subs = [
            rospy.Subscriber(t.cmd_vel, Twist, self._on_cmd_vel, tcp_nodelay=True),
            rospy.Subscriber(t.reset_pose, Pose2D, self._on_reset_pose, tcp_nodelay=True),
        ]
        start = self.sim.world.start_pose
        self._services = [
            rospy.Service(t.reset, Empty, lambda _: self._serve("place", start)),
            rospy.Service(t.pause, Empty, lambda _: self._serve("pause", None)),
            rospy.Service(t.unpause, Empty, lambda _: self._serve("unpause", None)),
        ]
        rospy.set_param(READY_PARAM, os.getpid())

    # -- ROS callbacks (rospy's threads): queue the work for the simulator thread -------------------
    def _on_cmd_vel(self, msg: Any) -> None:
        self._request("drive", (msg.linear.x, msg.angular.z), "/cmd_vel linear.x, angular.z")

    def _on_reset_pose(self, msg: Any) -> None:
        self._request("place", (msg.x, msg.y, msg.theta), "/reset_pose x, y, theta")

    def _request(self, kind: str, values: tuple[float, ...], what: str) -> None:
        if all(math.isfinite(v) for v in values):
            self._requests.put((kind, values, None))
        else:
            rospy.logerr("ignored %s = %s: not finite", what, values)

    def _serve(self, kind: str, arg: Any) -> Any:
        done = threading.Event()
        self._requests.put((kind, arg, done))
        if not done.wait(SERVICE_TIMEOUT):
            raise rospy.ServiceException(f"the simulator did not finish {kind} within {SERVICE_TIMEOUT:g} s")
        return EmptyResponse()

    # -- the simulator thread ----------------------------------------------------------------------
    def spin(self) -> None:
        """Serve requests until ROS shuts down (SIGINT/SIGTERM or the master's shutdown call)."""
        try:
            while not rospy.is_shutdown():
                try:
                    kind, arg, done = self._requests.get(timeout=0.2)
                except queue.Empty:
                    continue
                self._handle(kind, arg)
                if done is not None:
                    done.set()
        finally:
            self.sim.close()

    def _handle(self, kind: str, arg: Any) -> None:
        if kind == "drive":
            if self._paused:
                self._held = arg
                return
            self._publish(self.sim.drive(*arg))
        elif kind == "place":
            self._publish(self.sim.place(arg))
        elif kind == "pause":
            self._paused = True
        elif kind == "unpause":
            self._paused, held, self._held = False, self._held, None
            if held is not None:
                self._publish(self.sim.drive(*held))

    def _publish(self, frame: Frame) -> None:
        stamp, cfg = stamp_of(frame.stamp_ns), self.sim.config
        if self._pub_clock.get_num_connections():
            self._pub_clock.publish(Clock(clock=stamp))
        self._pub_rgb.publish(image_msg(frame.rgb, stamp, RGB_FRAME))
        self._pub_depth.publish(image_msg(frame.depth, stamp, DEPTH_FRAME))
        self._pub_scan.publish(scan_msg(frame.ranges, frame.fov, cfg.lidar_range, cfg.control_period, stamp))
        if self._pub_bumper is not None:
            self._pub_bumper.publish(bumper_msg(frame.collided, stamp))
        self._pub_odom.publish(odom_msg(frame.pose, frame.velocity, stamp))


def run_sim_node(spec: SimNodeSpec, home: Path | None = None, timeout: float = 5.0) -> None:
    """Make this process the simulator node on ``spec.master_uri`` and serve until shut down."""
    init_process_node(spec.master_uri, NODE_NAME, timeout=timeout, home=home, anonymous=False, handle_signals=True)
    SimNode(spec).spin()


if __name__ == "__main__":
    run_sim_node(SimNodeSpec.model_validate_json(sys.argv[1]))
