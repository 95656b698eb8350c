"""Cyclone DDS set up the way the project's ROS 2 side uses it: on this machine only, one domain per simulator.

**Loopback only by default.** A participant made by :func:`participant` uses the ``lo`` interface with
multicast off and finds its peers by unicast on 127.0.0.1 (participant indices from 0, so the ports of a
domain are known, :func:`domain_in_use`). Cyclone still binds its receive sockets to all addresses, but it
sends nothing, discovery included, anywhere else. Setting ``CYCLONEDDS_URI`` (Cyclone's own way) to a
configuration of your own replaces this: that is how a real network is turned on (docs/ros2.md).

**QoS.** ROS 2 sensor drivers publish best effort, keep last few, volatile (``rmw_qos_profile_sensor_data``);
commands are reliable. The simulator publishes its sensors *reliable*, keep last 1: a best-effort
subscriber (RViz, Foxglove, a ROS 2 node with sensor-data QoS) still matches it, and the lock-step
environment, which subscribes reliable, never loses the one set that answers its command. Samples are
XCDR1 (plain CDR), as ``rmw_cyclonedds_cpp`` writes them.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from typing import Any

from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from navga3c.ros.fields import is_lockstep_set
from navga3c.ros2 import DdsError
from navga3c.ros2.messages import dds_topic

MAX_DOMAIN_ID = 232  # ROS 2: 0..232 (the last whose ports fit below 65,536)
MAX_PARTICIPANTS = 32  # per domain on this machine (unicast discovery probes this many indices)
LOOPBACK_CONFIG = f"""<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">
<General><Interfaces><NetworkInterface address="127.0.0.1" multicast="false"/></Interfaces>
<AllowMulticast>false</AllowMulticast><MaxMessageSize>65500B</MaxMessageSize><FragmentSize>62000B</FragmentSize></General>
<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>{MAX_PARTICIPANTS}</MaxAutoParticipantIndex>
<Peers><Peer Address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>"""

_CDR, _VOLATILE = Policy.DataRepresentation(use_cdrv0_representation=True), Policy.Durability.Volatile
_RELIABLE = Policy.Reliability.Reliable(duration(seconds=1))
SENSOR_QOS = Qos(_RELIABLE, Policy.History.KeepLast(1), _VOLATILE, _CDR)
COMMAND_QOS = Qos(_RELIABLE, Policy.History.KeepLast(10), _VOLATILE, _CDR)
SENSOR_DATA_QOS = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5), _VOLATILE, _CDR)
ANY_SAMPLE = SampleState.Any | ViewState.Any | InstanceState.Any
_domains: dict[int, Domain] = {}  # the loopback domains this process configured (kept alive with it)


class SensorTimeout(DdsError):
    """No complete set of sensor messages arrived in time."""


def check_domain_id(domain_id: int) -> int:
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise DdsError(f"ROS_DOMAIN_ID must be between 0 and {MAX_DOMAIN_ID}, got {domain_id}")
    return domain_id


def participant(domain_id: int) -> DomainParticipant:
    """A participant on ``domain_id``: loopback only unless ``CYCLONEDDS_URI`` says otherwise."""
    check_domain_id(domain_id)
    if not os.environ.get("CYCLONEDDS_URI") and domain_id not in _domains:
        _domains[domain_id] = Domain(domain_id, LOOPBACK_CONFIG)
    return DomainParticipant(domain_id)


def require_free_domain(domain_id: int) -> None:
    """Raise :class:`DdsError` if :func:`domain_in_use` says another participant already uses ``domain_id``."""
    if domain_in_use(domain_id):
        raise DdsError(
            f"ROS_DOMAIN_ID {domain_id} is already in use on this machine (another simulator or ROS 2 node): "
            "stop it or choose another domain"
        )


def domain_in_use(domain_id: int) -> bool:
    """Whether a participant configured as :func:`participant` does it already lives on ``domain_id`` on this
    machine: the first one takes participant index 0, whose unicast port (7410 + 250 · domain) is then bound."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("0.0.0.0", 7410 + 250 * check_domain_id(domain_id)))
        except OSError:
            return True
    return False


def writer(dp: DomainParticipant, ros_topic: str, kind: type, qos: Qos) -> DataWriter[Any]:
    return DataWriter(dp, Topic(dp, dds_topic(ros_topic), kind), qos=qos)


def reader(dp: DomainParticipant, ros_topic: str, kind: type, qos: Qos) -> DataReader[Any]:
    return DataReader(dp, Topic(dp, dds_topic(ros_topic), kind), qos=qos)


def take_valid(r: DataReader[Any], n: int) -> list[Any]:
    """Up to ``n`` samples taken from ``r``, without those that carry no data: a writer that goes away (an
    environment that closes, a simulator that stops) leaves one such sample, its instance's new state."""
    return [s for s in r.take(N=n) if s.sample_info.valid_data]


def stamp_ns(msg: Any) -> int:
    """The header stamp of a ROS 2 message in nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class Latest:
    """Readers of several topics (ROS topic → reader) and the latest sample of each, for lock-step sets.

    ``last``, if given, is the topic a set's publisher writes last: :meth:`wait` sleeps until it has come
    before it waits for the others, so a set that arrives in that order wakes it once, not once per topic.
    """

    def __init__(
        self, dp: DomainParticipant, readers: dict[str, DataReader[Any]], domain_id: int, last: str | None = None
    ) -> None:
        self.readers, self.domain_id, self.last = readers, domain_id, last
        self.latest: dict[str, Any] = {}
        self._conditions = {name: ReadCondition(r, ANY_SAMPLE) for name, r in readers.items()}
        self._waitset = WaitSet(dp)
        for condition in self._conditions.values():
            self._waitset.attach(condition)
        self._last_waitset = WaitSet(dp)
        if last is not None:
            self._last_waitset.attach(self._conditions[last])

    def clear(self) -> None:
        """Drop what arrived so far: the next :meth:`wait` takes only samples that arrive from now on."""
        self._take()
        self.latest.clear()

    def _take(self) -> None:
        for name, r in self.readers.items():
            samples = take_valid(r, 64)
            if samples:
                self.latest[name] = samples[-1]

    def _complete(self, after: dict[str, int], same_stamp: bool) -> bool:
        stamps = {name: stamp_ns(msg) for name, msg in self.latest.items()}
        return is_lockstep_set(stamps, len(self.readers), after, same_stamp)

    def wait(
        self, after: dict[str, int], timeout: float, watchdog: Callable[[], None] | None = None, same_stamp: bool = True
    ) -> dict[str, Any]:
        """The latest sample of every topic once each is stamped after ``after[topic]`` (ns; any if absent) and,
        with ``same_stamp``, all carry one stamp. Raises :class:`SensorTimeout` naming what is missing after
        ``timeout`` s; ``watchdog`` is called about every 0.1 s and may raise first."""
        deadline = time.monotonic() + timeout
        while True:
            self._take()
            if self._complete(after, same_stamp):
                return dict(self.latest)
            left = deadline - time.monotonic()
            if left <= 0:
                raise SensorTimeout(self._describe_timeout(timeout))
            if watchdog is not None:
                watchdog()
            waitset = self._waitset if self.last is None or self._arrived(self.last, after) else self._last_waitset
            waitset.wait(duration(seconds=min(left, 0.1)))

    def _arrived(self, name: str, after: dict[str, int]) -> bool:
        return name in self.latest and stamp_ns(self.latest[name]) > after.get(name, -1)

    def _describe_timeout(self, timeout: float) -> str:
        missing = [name for name in self.readers if name not in self.latest]
        got = {name: stamp_ns(msg) / 1e9 for name, msg in self.latest.items()}
        detail = f"nothing new on {', '.join(missing)}" if missing else f"stamps {got} do not form one set"
        return (
            f"timed out after {timeout:g} s waiting for sensor messages on ROS_DOMAIN_ID {self.domain_id} ({detail}); "
            "is the simulator (navga3c ros2-sim) or the robot running on that domain?"
        )

    def close(self) -> None:
        for condition in self._conditions.values():
            self._waitset.detach(condition)
        if self.last is not None:
            self._last_waitset.detach(self._conditions[self.last])


def wait_matched(
    readers: list[DataReader[Any]],
    writers: list[DataWriter[Any]],
    timeout: float,
    domain_id: int,
    watchdog: Callable[[], None] | None = None,
) -> None:
    """Wait until each reader has a matched writer and each writer a matched reader (discovery done)."""
    deadline = time.monotonic() + timeout
    while True:
        missing = [
            f"no publisher of {r.topic.name}" for r in readers if r.get_subscription_matched_status().current_count == 0
        ]
        missing += [
            f"no subscriber to {w.topic.name}" for w in writers if w.get_publication_matched_status().current_count == 0
        ]
        if not missing:
            return
        if time.monotonic() >= deadline:
            raise DdsError(
                f"after {timeout:g} s on ROS_DOMAIN_ID {domain_id}: {'; '.join(missing)}; is the simulator "
                "(navga3c ros2-sim) or the robot running on that domain, with the same DDS configuration?"
            )
        if watchdog is not None:
            watchdog()
        time.sleep(0.01)
