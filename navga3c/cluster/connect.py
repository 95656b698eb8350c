"""Joining a Ray cluster: ``local`` starts one on this machine, ``HOST:PORT`` (or ``auto``) joins a running one."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from contextlib import contextmanager

import ray

LOCAL = "local"
ANSWER_SECONDS = 5.0
# Objects up to this size go back to their owner inside the task's reply instead of through the object
# stores: an agent's observations (170 kB a tick at 8 robots) and its rollouts (up to 3.4 MB) then
# take one message to the driver, not a store, a transfer between nodes and a read. A cluster started
# with ``ray start`` gets it from ``RAY_max_direct_call_object_size`` on every node (docs/cluster.md).
INLINE_OBJECT_BYTES = 8 * 2**20
SYSTEM_CONFIG = {"max_direct_call_object_size": INLINE_OBJECT_BYTES}


class ClusterError(RuntimeError):
    """No Ray cluster answers at the address given; the message names it."""


def _check_answers(address: str) -> None:
    """Fail at once, naming ``address``, when nothing listens there (Ray itself retries for a minute)."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise ClusterError(f"--ray {address!r}: expected HOST:PORT of a Ray head node (ray start --head), or local")
    try:
        socket.create_connection((host, int(port)), timeout=ANSWER_SECONDS).close()
    except OSError as error:
        raise ClusterError(f"--ray {address}: no Ray head node answers there ({error.strerror or error})") from error


def connect(address: str) -> None:
    """Connect this process to the cluster at ``address`` (once; later calls do nothing)."""
    if address not in (LOCAL, "auto"):
        _check_answers(address)
    if ray.is_initialized():
        return
    if address == LOCAL:
        ray.init(include_dashboard=False, configure_logging=False, _system_config=SYSTEM_CONFIG)
    else:
        ray.init(address=address, configure_logging=False)


@contextmanager
def on_cluster(address: str) -> Iterator[None]:
    """Connected to the cluster at ``address`` for the block; leaving it ends the job's actors and tasks (and a
    cluster that ``local`` started)."""
    connect(address)
    try:
        yield
    finally:
        ray.shutdown()
