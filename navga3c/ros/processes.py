"""The processes of ROS multimaster (:class:`~navga3c.lifetime.ChildProcess`: none outlives the process that
started it, each stopped by its own process group id, never by name); ``rosmaster --core`` on the first free
loopback port (a master is ours only if it reports our child's pid)."""

from __future__ import annotations

import shutil
import socket
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from navga3c.lifetime import ChildProcess
from navga3c.ros import RosError
from navga3c.ros.master import MasterClient, master_uri, ros_environ

MAX_PORT_TRIES = 50


def port_is_free(port: int) -> bool:
    """Whether nothing listens on loopback ``port`` (probed as ``rosmaster`` binds: connections of a master
    that just stopped, left in TIME_WAIT, do not count)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_ports(start: int) -> Iterator[int]:
    """Ports from ``start`` upwards that are free now, at most ``MAX_PORT_TRIES`` of them tried."""
    for port in range(start, min(start + MAX_PORT_TRIES, 65536)):
        if port_is_free(port):
            yield port


def _answers_as(uri: str, master: ChildProcess, timeout: float) -> bool:
    """Wait until the master at ``uri`` answers: True if it is ``master``, False if it died or is another's."""
    client = MasterClient(uri, timeout=0.5)
    deadline = time.monotonic() + timeout
    while master.alive() and time.monotonic() < deadline:
        try:
            return client.pid() == master.pid
        except RosError:
            time.sleep(0.02)
    return False


def start_master(ports: Iterable[int], root: Path, timeout: float = 10.0) -> tuple[int, ChildProcess]:
    """``rosmaster --core`` on the first of ``ports`` where it comes up as ours; its home is ``root/ros-PORT``.

    A port another process takes first is skipped: ``rosmaster`` then hangs rather than exits, so a master
    counts as started only when the one answering reports our child's pid.
    """
    rosmaster = shutil.which("rosmaster")
    if rosmaster is None:
        raise RosError("rosmaster is not installed: run `bash scripts/setup.sh` (Debian's python3-rosmaster)")
    tried = []
    for port in ports:
        home = root / f"ros-{port}"
        (home / "log").mkdir(parents=True, exist_ok=True)
        uri = master_uri(port)
        argv = [rosmaster, "--core", "-p", str(port)]
        master = ChildProcess("ROS master", argv, ros_environ(uri, home), home / "master.log")
        if _answers_as(uri, master, timeout):
            return port, master
        master.stop()
        tried.append(port)
    raise RosError(f"could not start a ROS master on port(s) {tried or 'none free'}; see the logs in {root}")
