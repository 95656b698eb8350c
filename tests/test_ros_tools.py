"""``navga3c ros-sim`` seen by Debian's standard ROS clients: ``rostopic`` and ``rosservice`` list, drive, reset."""

import os
import re
import signal
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import pytest
from ros_support import no_ros_process_survives, require_ros, started, wait_gone  # noqa: F401

require_ros()

from navga3c.ros.master import MasterClient, master_uri, ros_environ  # noqa: E402

PORT = 11501


def client_env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, **ros_environ(master_uri(PORT), tmp_path / "clients")}


def ros(tmp_path: Path, *argv: str, timeout: float = 20) -> str:
    """Run a ROS command line tool against the test's master; its standard output."""
    done = subprocess.run(argv, env=client_env(tmp_path), capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{' '.join(argv)} failed: {done.stderr}"
    return done.stdout


def publish_once(tmp_path: Path, topic: str, kind: str, value: str) -> subprocess.Popen:
    """``rostopic pub -1``: it sends once, then holds the message for 3 s; the test stops it when answered."""
    return subprocess.Popen(["rostopic", "pub", "-1", topic, kind, value], env=client_env(tmp_path),
                            stdout=subprocess.DEVNULL)  # fmt: skip


def echo(tmp_path: Path, field: str, messages: int) -> subprocess.Popen:
    """``rostopic echo -n MESSAGES FIELD`` in the background, returned once the simulator node is connected to it."""
    process = subprocess.Popen(["rostopic", "echo", "-n", str(messages), field], env=client_env(tmp_path),
                               stdout=subprocess.PIPE, text=True)  # fmt: skip
    topic = "/" + field.split("/")[1]
    node = xmlrpc.client.ServerProxy(MasterClient(master_uri(PORT)).call("lookupNode", "/navga3c_sim"))
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        _, _, connections = node.getBusInfo("/test")  # the node's Slave API: [id, peer, direction, transport, topic, …]
        if any(c[1].startswith("/rostopic") and c[2] == "o" and c[4] == topic for c in connections):
            return process
        time.sleep(0.05)
    process.kill()
    pytest.fail(f"rostopic echo {field} did not connect to the simulator node")


def positions(echoing: subprocess.Popen, publisher: subprocess.Popen | None = None) -> list[tuple[float, float]]:
    """The x, y of each message that ``echoing`` printed; then ``publisher``, if any, is stopped."""
    out, _ = echoing.communicate(timeout=20)
    if publisher is not None:
        publisher.terminate()
        publisher.wait(10)
    return [(float(x), float(y)) for x, y in re.findall(r"^x: (\S+)\ny: (\S+)$", out, re.M)]


def test_rostopic_and_rosservice_see_drive_and_reset_the_simulator(tmp_path: Path):
    navga3c = Path(sys.executable).with_name("navga3c")
    sim = subprocess.Popen(
        [str(navga3c), "ros-sim", "--port", str(PORT), "--image-size", "32", "--home", str(tmp_path / "sim")],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = sim.stdout.readline()
        master_pid = int(re.search(r"started a ROS master on .* \(pid (\d+)", line).group(1))
        started([sim.pid, master_pid])
        client, deadline = MasterClient(master_uri(PORT)), time.monotonic() + 20
        while client.param("/navga3c_sim/pid") != sim.pid and time.monotonic() < deadline:
            time.sleep(0.1)

        topics = dict(re.findall(r"^ \* (\S+) \[(\S+)\]", ros(tmp_path, "rostopic", "list", "-v"), re.M))
        assert topics["/camera/rgb/image_raw"] == topics["/camera/depth/image_raw"] == "sensor_msgs/Image"
        assert topics["/scan"] == "sensor_msgs/LaserScan" and topics["/odom"] == "nav_msgs/Odometry"
        assert topics["/bumper"] == "sensor_msgs/Range" and topics["/cmd_vel"] == "geometry_msgs/Twist"
        assert topics["/reset_pose"] == "geometry_msgs/Pose2D"
        services = ros(tmp_path, "rosservice", "list").split()
        assert {"/reset_simulation", "/pause_physics", "/unpause_physics"} <= set(services)

        odom = echo(tmp_path, "/odom/pose/pose/position", 1)  # nothing is sent before a command
        pub = publish_once(tmp_path, "/reset_pose", "geometry_msgs/Pose2D", "{x: 3.0, y: 1.0, theta: 0.0}")
        assert positions(odom, pub) == [(3.0, 1.0)], "placed where rostopic said"

        odom = echo(tmp_path, "/odom/pose/pose/position", 2)  # the latched pose at once, then the answer
        pub = publish_once(tmp_path, "/cmd_vel", "geometry_msgs/Twist", "{linear: {x: 0.2}}")
        latched, (x, y) = positions(odom, pub)
        assert latched == (3.0, 1.0), "a new subscriber gets the latest odometry at once"
        assert x == pytest.approx(3.02, abs=0.003) and y == pytest.approx(1.0, abs=1e-6), "drove 0.02 m east"

        odom = echo(tmp_path, "/odom/pose/pose/position", 2)
        ros(tmp_path, "rosservice", "call", "/reset_simulation")
        assert positions(odom)[1] == (1.0, 1.0), "back at the corridor map's start"
    finally:
        sim.send_signal(signal.SIGTERM)
        sim.wait(20)
    assert sim.returncode == 0
    assert not wait_gone([master_pid], 5.0), "ros-sim stops the master it started"
