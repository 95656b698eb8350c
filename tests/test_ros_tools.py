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


def ros(tmp_path: Path, *argv: str, timeout: float = 20) -> str:
    """Run a ROS command line tool against the test's master; its standard output."""
    env = {**os.environ, **ros_environ(master_uri(PORT), tmp_path / "clients")}
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{' '.join(argv)} failed: {done.stderr}"
    return done.stdout


def echo_once(tmp_path: Path, field: str) -> subprocess.Popen:
    """``rostopic echo -n 1 FIELD`` in the background, returned once the simulator node is connected to it."""
    env = {**os.environ, **ros_environ(master_uri(PORT), tmp_path / "clients")}
    echo = subprocess.Popen(["rostopic", "echo", "-n", "1", field], env=env, stdout=subprocess.PIPE, text=True)
    topic = "/" + field.split("/")[1]
    node = xmlrpc.client.ServerProxy(MasterClient(master_uri(PORT)).call("lookupNode", "/navga3c_sim"))
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        _, _, connections = node.getBusInfo("/test")  # the node's Slave API: [id, peer, direction, transport, topic, …]
        if any(c[1].startswith("/rostopic") and c[2] == "o" and c[4] == topic for c in connections):
            return echo
        time.sleep(0.05)
    echo.kill()
    pytest.fail(f"rostopic echo {field} did not connect to the simulator node")


def position(echo: subprocess.Popen) -> tuple[float, float]:
    out, _ = echo.communicate(timeout=20)
    x, y = (float(re.search(rf"^{axis}: (\S+)$", out, re.M).group(1)) for axis in "xy")
    return x, y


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

        topics = ros(tmp_path, "rostopic", "list").split()
        for topic in ("/cmd_vel", "/camera/rgb/image_raw", "/camera/depth/image_raw", "/scan", "/odom", "/bumper"):
            assert topic in topics
        assert ros(tmp_path, "rostopic", "type", "/scan").strip() == "sensor_msgs/LaserScan"
        assert ros(tmp_path, "rostopic", "type", "/bumper").strip() == "sensor_msgs/Range"
        services = ros(tmp_path, "rosservice", "list").split()
        assert {"/reset_simulation", "/pause_physics", "/unpause_physics"} <= set(services)
        assert ros(tmp_path, "rosservice", "type", "/reset_simulation").strip() == "std_srvs/Empty"

        echo = echo_once(tmp_path, "/odom/pose/pose/position")
        ros(tmp_path, "rostopic", "pub", "-1", "/reset_pose", "geometry_msgs/Pose2D", "{x: 3.0, y: 1.0, theta: 0.0}")
        assert position(echo) == (3.0, 1.0), "placed where rostopic said"

        echo = echo_once(tmp_path, "/odom/pose/pose/position")
        ros(tmp_path, "rostopic", "pub", "-1", "/cmd_vel", "geometry_msgs/Twist", "{linear: {x: 0.2}}")
        x, y = position(echo)
        assert x == pytest.approx(3.02, abs=0.003) and y == pytest.approx(1.0, abs=1e-6), "drove 0.02 m east"

        echo = echo_once(tmp_path, "/odom/pose/pose/position")
        ros(tmp_path, "rosservice", "call", "/reset_simulation")
        assert position(echo) == (1.0, 1.0), "back at the corridor map's start"
    finally:
        sim.send_signal(signal.SIGTERM)
        sim.wait(20)
    assert sim.returncode == 0
    assert not wait_gone([master_pid], 5.0), "ros-sim stops the master it started"
