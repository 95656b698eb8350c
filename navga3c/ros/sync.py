"""Sensing over ROS: after a command, wait for the sensor messages that answer it (one lock-step set).

Shared by the environment (:mod:`navga3c.ros.env`) and the drive node (:mod:`navga3c.ros.drive`). Every
wait has a timeout and names what is missing; an optional watchdog (e.g. "is the simulator process still
alive?") is polled while waiting, so that a dead simulator is reported at once rather than at the timeout.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Callable
from functools import partial
from typing import Any

import rospy

from navga3c.ros import RosError
from navga3c.ros.fields import is_lockstep_set

WATCH_INTERVAL = 0.1


def lockstep_publisher(topic: str, kind: type, latch: bool = False) -> rospy.Publisher:
    """A publisher that writes to its subscribers in the calling thread (``queue_size=None``).

    In lock-step traffic nothing queues up, and skipping rospy's per-connection writer threads saves
    thread switches on every message. rospy warns about the missing queue size: here it is deliberate.
    ``latch``: each new subscriber gets the latest message as soon as it is connected. A sensor publisher
    needs it: rospy's subscriber counts a connection as soon as the publisher's header has come, before the
    publisher has added it, so without a latch a message sent in between would never reach it.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "The publisher should be created with an explicit", SyntaxWarning)
        return rospy.Publisher(topic, kind, queue_size=None, tcp_nodelay=True, latch=latch)


class SensorSync:
    """Subscribes to ``topics`` (name → message class) and keeps the latest message of each."""

    def __init__(self, topics: dict[str, type], master_uri: str) -> None:
        self.master_uri = master_uri
        self._cond = threading.Condition()
        self._latest: dict[str, Any] = {}
        self._subscribers = [
            rospy.Subscriber(name, kind, partial(self._store, name), tcp_nodelay=True) for name, kind in topics.items()
        ]

    def _store(self, topic: str, msg: Any) -> None:
        with self._cond:
            self._latest[topic] = msg
            if len(self._latest) == len(self._subscribers):  # wake the waiter only when a set may be complete
                self._cond.notify_all()

    def clear(self) -> None:
        """Forget what arrived so far: the next :meth:`wait` takes only messages that arrive from now on."""
        with self._cond:
            self._latest.clear()

    def _complete(self, after: dict[str, int], same_stamp: bool) -> bool:
        stamps = {name: msg.header.stamp.to_nsec() for name, msg in self._latest.items()}
        return is_lockstep_set(stamps, len(self._subscribers), after, same_stamp)

    def wait(
        self,
        after: dict[str, int],
        timeout: float,
        watchdog: Callable[[], None] | None = None,
        same_stamp: bool = True,
    ) -> dict[str, Any]:
        """The latest message of every topic once each is stamped after ``after[topic]`` (ns; any if absent).

        ``same_stamp``: also wait until all carry one stamp (one lock-step set); a robot's free-running
        sensors have their own clocks. Raises :class:`RosError` naming what is missing after ``timeout``
        seconds; ``watchdog`` is called every ``WATCH_INTERVAL`` seconds and may raise first.
        """
        deadline = time.monotonic() + timeout
        with self._cond:
            while not self._complete(after, same_stamp):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RosError(self._describe_timeout(after, timeout))
                if not self._cond.wait(min(left, WATCH_INTERVAL)) and watchdog is not None:
                    self._cond.release()
                    try:
                        watchdog()
                    finally:
                        self._cond.acquire()
            return dict(self._latest)

    def _describe_timeout(self, after: dict[str, int], timeout: float) -> str:
        got = {name: msg.header.stamp.to_sec() for name, msg in self._latest.items()}
        missing = [sub.name for sub in self._subscribers if sub.name not in got]
        detail = f"nothing new on {', '.join(missing)}" if missing else f"stamps {got} do not form one set"
        newer = " newer than the command" if after else ""
        return (
            f"timed out after {timeout:g} s waiting for sensor messages{newer} from the simulator or robot "
            f"behind the ROS master at {self.master_uri} ({detail}); is the simulator node running and unpaused? "
            f"(try ROS_MASTER_URI={self.master_uri} rostopic list)"
        )

    def wait_connected(
        self, publishers: list[rospy.Publisher], timeout: float, watchdog: Callable[[], None] | None = None
    ) -> None:
        """Wait until each subscription has a publisher and each of ``publishers`` a subscriber."""
        deadline = time.monotonic() + timeout
        while True:
            missing = [f"no publisher of {sub.name}" for sub in self._subscribers if sub.get_num_connections() == 0]
            missing += [f"no subscriber to {pub.name}" for pub in publishers if pub.get_num_connections() == 0]
            if not missing:
                return
            if time.monotonic() >= deadline:
                raise RosError(
                    f"after {timeout:g} s on the ROS master at {self.master_uri}: {'; '.join(missing)}; "
                    "is the simulator node (or the robot) running?"
                )
            if watchdog is not None:
                watchdog()
            time.sleep(0.01)

    def unregister(self) -> None:
        for sub in self._subscribers:
            sub.unregister()
