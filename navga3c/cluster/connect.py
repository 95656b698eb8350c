"""Joining a Ray cluster: ``local`` starts one on this machine, ``HOST:PORT`` (or ``auto``) joins a running one.

Loopback: Ray rewrites a loopback address (``127.0.0.1``, ``localhost``) into the machine's network
address before it connects, and registers the driver under that address too, so a head that really
listens on loopback (``Cluster(head_node_args={"node_ip_address": "127.0.0.1"})``) is never found and
``ray.init`` retries for minutes. :func:`connect` pins this process's node address to 127.0.0.1 whenever
the cluster is on loopback (``local`` included, which then binds every port it opens to 127.0.0.1), and
gives up on joining a running cluster after ``JOIN_SECONDS`` with one line naming the address wherever
Ray would retry on (a port that is no Ray head's, a head that asks for a token).
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import ray
from ray._private import ray_constants

LOCAL = "local"
LOOPBACK = "127.0.0.1"
ANSWER_SECONDS = 5.0
JOIN_SECONDS = 20.0
# Objects up to this size go back to their owner inside the task's reply instead of through the object
# stores: an agent's observations (170 kB a tick at 8 robots) and its rollouts (up to 3.4 MB) then
# take one message to the driver, not a store, a transfer between nodes and a read. A cluster started
# with ``ray start`` gets it from ``RAY_max_direct_call_object_size`` on every node (docs/cluster.md).
INLINE_OBJECT_BYTES = 8 * 2**20
SYSTEM_CONFIG = {"max_direct_call_object_size": INLINE_OBJECT_BYTES}


class ClusterError(RuntimeError):
    """No Ray cluster answers at the address given, or it does not let this driver join; the message names it."""


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine's loopback interface."""
    if host == "localhost":
        return True
    try:
        address = ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        return False
    mapped = getattr(address, "ipv4_mapped", None)  # ::ffff:127.0.0.1, as a dual-stack socket shows it
    return bool(address.is_loopback or (mapped is not None and mapped.is_loopback))


def pin_node_address_to_loopback() -> None:
    """Make Ray take 127.0.0.1 as this process's node address (instead of the network address it would
    resolve a loopback address to); for drivers of clusters whose nodes all run on loopback.

    Ray offers no argument for this: ``_node_ip_address="127.0.0.1"`` is resolved the same way. Its
    switch for one-machine clusters (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read at import) is what makes
    its address lookup answer with loopback; it is set here on the imported constant, for this process."""
    ray_constants.ENABLE_RAY_CLUSTER = False


def _split(address: str) -> tuple[str, int]:
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise ClusterError(f"--ray {address!r}: expected HOST:PORT of a Ray head node (ray start --head), or local")
    return host, int(port)


def _check_answers(host: str, port: int, address: str) -> None:
    """Fail at once, naming ``address``, when nothing listens there (Ray itself retries for a minute)."""
    try:
        socket.create_connection((host.strip("[]"), port), timeout=ANSWER_SECONDS).close()
    except OSError as error:
        raise ClusterError(f"--ray {address}: no Ray head node answers there ({error.strerror or error})") from error


def _init_within(seconds: float, given: str, **kwargs: Any) -> None:
    """``ray.init(**kwargs)``, or :class:`ClusterError` naming the ``given`` address if it has not joined
    within ``seconds``."""
    failure: list[BaseException] = []

    def join() -> None:
        try:
            ray.init(**kwargs)
        except BaseException as error:  # handed to the caller's thread
            failure.append(error)

    thread = threading.Thread(target=join, name="ray-init", daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        raise ClusterError(
            f"--ray {given}: the server there did not let this driver join within {seconds:.0f} s "
            "(not a Ray head of this Ray version, or one that asks for a token: docs/cluster.md)"
        )
    if failure:
        error = failure[0]
        why = " ".join(str(error).split())[:300]
        raise ClusterError(
            f"--ray {given}: {type(error).__name__}: {why} (a head that asks for a token needs "
            "RAY_AUTH_MODE=token and its token here: docs/cluster.md)"
        ) from error


def connect(address: str) -> None:
    """Connect this process to the cluster at ``address`` (once; later calls do nothing): ``local`` starts a
    cluster of its own on 127.0.0.1, ``auto`` joins the one ``ray start`` left on this machine."""
    on_loopback = False
    if address not in (LOCAL, "auto"):  # a bad or silent address is an error even when already connected
        host, port = _split(address)
        _check_answers(host, port, address)
        on_loopback = is_loopback(host)
    if ray.is_initialized():
        return
    if address == LOCAL:  # a cluster of its own, even while another runs on this machine
        pin_node_address_to_loopback()
        ray.init(
            address=LOCAL,
            _node_ip_address=LOOPBACK,
            include_dashboard=False,
            configure_logging=False,
            _system_config=SYSTEM_CONFIG,
        )
        return
    if on_loopback:
        pin_node_address_to_loopback()
    _init_within(JOIN_SECONDS, address, address=address, configure_logging=False)


@contextmanager
def on_cluster(address: str) -> Iterator[None]:
    """Connected to the cluster at ``address`` for the block; leaving it ends the job's actors and tasks (and a
    cluster that ``local`` started)."""
    connect(address)
    try:
        yield
    finally:
        ray.shutdown()
