"""Talking to a ROS master safely: XML-RPC with timeouts, and one rospy node per process (docs/ros.md).

``rospy.init_node`` blocks forever when no master answers, and its master URI is fixed for the life of
the process, so :func:`init_process_node` first checks the master with a timeout and refuses a second
master in the same process. Every ROS process we start gets loopback-only networking
(``ROS_IP=127.0.0.1``, ``ROS_HOSTNAME=localhost``) and its own ``ROS_HOME`` and log folder.
"""

from __future__ import annotations

import http.client
import os
import re
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

from navga3c.ros import RosError, require_ros

CALLER_ID = "/navga3c_launcher"
_URI = re.compile(r"^http://(localhost|127\.0\.0\.1|[\w.-]+):(\d{1,5})/?$")


def master_uri(port: int, host: str = "localhost") -> str:
    return f"http://{host}:{port}"


def port_of(uri: str) -> int:
    """The port of a master URI such as ``http://localhost:11311``; a clear error for anything else."""
    match = _URI.match(uri)
    if not match or not 0 < int(match.group(2)) < 65536:
        raise RosError(f"not a ROS master URI: {uri!r} (expected http://HOST:PORT, e.g. http://localhost:11311)")
    return int(match.group(2))


def ros_environ(uri: str, home: Path) -> dict[str, str]:
    """Environment variables of a ROS process bound to master ``uri`` with its files under ``home``."""
    return {
        "ROS_MASTER_URI": uri,
        "ROS_IP": "127.0.0.1",
        "ROS_HOSTNAME": "localhost",
        "ROS_HOME": str(home),
        "ROS_LOG_DIR": str(home / "log"),
    }


class _TimeoutTransport(xmlrpc.client.Transport):
    def __init__(self, timeout: float) -> None:
        super().__init__()
        self._timeout = timeout

    def make_connection(self, host: Any) -> http.client.HTTPConnection:
        connection = super().make_connection(host)
        connection.timeout = self._timeout
        return connection


class MasterClient:
    """The ROS Master API over XML-RPC, each call bounded by ``timeout`` seconds."""

    def __init__(self, uri: str, timeout: float = 1.0) -> None:
        port_of(uri)
        self.uri = uri
        self._proxy = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport(timeout))

    def call(self, method: str, *args: Any) -> Any:
        """The value of a successful Master API call; :class:`RosError` if it fails or nothing answers."""
        try:
            code, message, value = getattr(self._proxy, method)(CALLER_ID, *args)
        except (OSError, xmlrpc.client.Error, http.client.HTTPException) as err:
            raise RosError(f"the ROS master at {self.uri} does not answer {method} ({err})") from err
        if code != 1:
            raise RosError(f"the ROS master at {self.uri} refused {method}{args}: {message}")
        return value

    def pid(self) -> int:
        return int(self.call("getPid"))

    def param(self, name: str) -> Any | None:
        """A parameter's value, or None if it is not set."""
        return self.call("getParam", name) if self.call("hasParam", name) else None


def wait_for_master(uri: str, timeout: float) -> int:
    """The pid of the master at ``uri`` once it answers; :class:`RosError` after ``timeout`` seconds."""
    client = MasterClient(uri, timeout=min(1.0, timeout))
    deadline = time.monotonic() + timeout
    while True:
        try:
            return client.pid()
        except RosError as err:
            if time.monotonic() >= deadline:
                raise RosError(
                    f"no ROS master answers at {uri} within {timeout:g} s ({err.__cause__ or err}); "
                    f"start one, e.g. `navga3c ros-sim --port {port_of(uri)}`"
                ) from err
            time.sleep(0.05)


def init_process_node(
    uri: str,
    name: str,
    timeout: float = 5.0,
    home: Path | None = None,
    anonymous: bool = True,
    handle_signals: bool = False,
) -> None:
    """Make this process a ROS node on master ``uri`` (once per process; the master must answer first).

    A second call with the same master is a no-op; with another master it raises, since rospy cannot
    switch masters: run each environment over ROS in its own process. ``handle_signals`` lets rospy shut
    the node down on SIGINT/SIGTERM (for a node process; an agent process keeps its own handlers).
    """
    require_ros()
    import rospy

    if rospy.core.is_initialized():
        current = os.environ.get("ROS_MASTER_URI")
        if current != uri:
            raise RosError(
                f"this process is already a ROS node on master {current}; rospy cannot also join {uri}: "
                "run each environment over ROS in its own process"
            )
        return
    wait_for_master(uri, timeout)
    environ = ros_environ(uri, home) if home is not None else {"ROS_MASTER_URI": uri}
    environ.setdefault("ROS_IP", "127.0.0.1")
    environ.setdefault("ROS_HOSTNAME", "localhost")
    if home is not None:
        (home / "log").mkdir(parents=True, exist_ok=True)
    os.environ.update(environ)
    rospy.init_node(name, argv=[], anonymous=anonymous, disable_signals=not handle_signals, disable_rosout=True)
