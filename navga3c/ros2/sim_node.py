"""The embedded simulator as a ROS 2 participant on one ``ROS_DOMAIN_ID`` (``navga3c ros2-sim``).

Lock-step as the ROS 1 node (:class:`~navga3c.ros.lockstep.LockstepSim`): each ``/cmd_vel`` Twist drives
the robot one control period, each ``/reset_pose`` Pose2D places it at rest, and either is answered by one
set of messages under one stamp (camera, depth, scan, bumper, odometry last; tf and clock when someone
subscribes to them; :mod:`navga3c.ros2.interface`). Nothing is published without a command. All simulator
work happens in the thread that calls :meth:`Ros2SimNode.spin` (it owns the OpenGL context); SIGINT and
SIGTERM end it.

Once its readers and writers exist, the node writes its pid to ``spec.ready_file`` (if given): the
launcher's sign that it is up.
"""

from __future__ import annotations

import math
import os
import signal
import sys
from pathlib import Path
from typing import Any

from cyclonedds.core import ReadCondition, WaitSet
from cyclonedds.pub import DataWriter
from cyclonedds.util import duration
from pydantic import BaseModel, ConfigDict

from navga3c.ros.fields import DEPTH_FRAME, RGB_FRAME
from navga3c.ros.lockstep import Frame, LockstepSim
from navga3c.ros2 import messages as m
from navga3c.ros2.dds import ANY_SAMPLE, COMMAND_QOS, SENSOR_QOS, participant, reader, take_valid, writer
from navga3c.ros2.interface import Ros2Topics, bumper_msg, image_msg, odom_msg, scan_msg, tf_msg, time_msg
from navga3c.sim.scene import SimConfig


class Ros2SimSpec(BaseModel):
    """Everything a ROS 2 simulator process needs (passed to it as JSON)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    domain: int
    map: str = "corridor"
    sim: SimConfig = SimConfig()
    topics: Ros2Topics = Ros2Topics()
    ready_file: Path | None = None


class Ros2SimNode:
    """One simulator on one DDS domain (see the module docstring)."""

    def __init__(self, spec: Ros2SimSpec) -> None:
        self.sim = LockstepSim(spec.map, spec.sim)
        self.dp = participant(spec.domain)
        t = spec.topics
        self._cmd = reader(self.dp, t.cmd_vel, m.Twist, COMMAND_QOS)
        self._reset = reader(self.dp, t.reset_pose, m.Pose2D, COMMAND_QOS)
        self._out = {
            "rgb": writer(self.dp, t.rgb, m.Image, SENSOR_QOS),
            "depth": writer(self.dp, t.depth, m.Image, SENSOR_QOS),
            "scan": writer(self.dp, t.scan, m.LaserScan, SENSOR_QOS),
            "odom": writer(self.dp, t.odom, m.Odometry, SENSOR_QOS),
            "tf": writer(self.dp, t.tf, m.TFMessage, SENSOR_QOS),
            "clock": writer(self.dp, t.clock, m.Clock, SENSOR_QOS),
        }
        if t.bumper:
            self._out["bumper"] = writer(self.dp, t.bumper, m.Range, SENSOR_QOS)
        self._waitset = WaitSet(self.dp)
        for r in (self._cmd, self._reset):
            self._waitset.attach(ReadCondition(r, ANY_SAMPLE))
        self._running = True
        if spec.ready_file is not None:
            spec.ready_file.write_text(str(os.getpid()))

    def stop(self, *_: Any) -> None:
        self._running = False

    def spin(self) -> None:
        """Answer commands until :meth:`stop` (SIGINT or SIGTERM in ``navga3c ros2-sim``)."""
        try:
            while self._running:
                self._waitset.wait(duration(seconds=0.2))
                for p in take_valid(self._reset, 16):
                    if _finite("/reset_pose x, y, theta", p.x, p.y, p.theta):
                        self._publish(self.sim.place((p.x, p.y, p.theta)))
                for t in take_valid(self._cmd, 16):
                    if _finite("/cmd_vel linear.x, angular.z", t.linear.x, t.angular.z):
                        self._publish(self.sim.drive(t.linear.x, t.angular.z))
        finally:
            self.sim.close()

    def _publish(self, frame: Frame) -> None:
        ns, cfg, out = frame.stamp_ns, self.sim.config, self._out
        if _subscribed(out["clock"]):
            out["clock"].write(m.Clock(clock=time_msg(ns)))
        if _subscribed(out["tf"]):
            out["tf"].write(tf_msg(frame.pose, ns))
        out["rgb"].write(image_msg(frame.rgb, ns, RGB_FRAME))
        out["depth"].write(image_msg(frame.depth, ns, DEPTH_FRAME))
        out["scan"].write(scan_msg(frame.ranges, frame.fov, cfg.lidar_range, cfg.control_period, ns))
        if "bumper" in out:
            out["bumper"].write(bumper_msg(frame.collided, ns))
        out["odom"].write(odom_msg(frame.pose, frame.velocity, ns))


def _subscribed(w: DataWriter[Any]) -> bool:
    """Whether anyone reads ``w``'s topic: ``/clock`` and ``/tf`` are written only then (each write costs some
    50 µs of a step, and the environment reads neither)."""
    return bool(w.get_publication_matched_status().current_count)


def _finite(what: str, *values: float) -> bool:
    if all(math.isfinite(v) for v in values):
        return True
    print(f"ignored {what} = {values}: not finite", file=sys.stderr, flush=True)
    return False


def run_sim_node(spec: Ros2SimSpec) -> None:
    """Make this process the simulator on ``spec.domain`` and serve until SIGINT or SIGTERM."""
    node = Ros2SimNode(spec)
    signal.signal(signal.SIGTERM, node.stop)
    signal.signal(signal.SIGINT, node.stop)
    node.spin()


if __name__ == "__main__":
    run_sim_node(Ros2SimSpec.model_validate_json(sys.argv[1]))
