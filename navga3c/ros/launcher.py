"""ROS Multimaster (paper §II-B, Fig. 2): each agent's simulator behind its own ``rosmaster``.

:class:`RosSim` starts one ``rosmaster --core`` on a free loopback port (ports in use are skipped) with
its own ``ROS_HOME`` and log folder, and one simulator node on it, both processes of
:mod:`navga3c.ros.processes`; it notices when either dies (:meth:`RosSim.check`) and starts both again on
the same port (:meth:`RosSim.restart`). :mod:`navga3c.ros.fleet` builds the ``ros`` backend on it.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

from navga3c.lifetime import ChildProcess
from navga3c.ros import DEFAULT_BASE_PORT, RosError
from navga3c.ros.interface import Topics
from navga3c.ros.master import MasterClient, master_uri, ros_environ
from navga3c.ros.processes import free_ports, start_master
from navga3c.ros.sim_node import READY_PARAM, SimNodeSpec
from navga3c.sim.maps import load_map
from navga3c.sim.scene import SimConfig


class RosSim:
    """One ``rosmaster`` and one simulator node on it (see the module docstring)."""

    def __init__(
        self,
        map: str | Path = "corridor",
        sim: SimConfig | None = None,
        topics: Topics | None = None,
        base_port: int = DEFAULT_BASE_PORT,
        root: Path | None = None,
        timeout: float = 10.0,
    ) -> None:
        if not isinstance(map, str | Path):
            raise TypeError(f"map must be a shipped map name or a map file path (the node loads it), got {map!r}")
        load_map(map)  # a bad map is an error here, not in the node's log
        self.map, self.sim, self.topics = str(map), sim or SimConfig(), topics or Topics()
        self.timeout = timeout
        self._own_root = root is None
        self.root = Path(tempfile.mkdtemp(prefix="navga3c-ros-")) if root is None else root
        self.root.mkdir(parents=True, exist_ok=True)
        self.master: ChildProcess | None = None
        self.node: ChildProcess | None = None
        try:
            self._start(free_ports(base_port))
        except BaseException:
            self.close()
            raise

    @property
    def uri(self) -> str:
        return master_uri(self.port)

    @property
    def home(self) -> Path:
        """``ROS_HOME`` of this master and of the processes on it."""
        return self.root / f"ros-{self.port}"

    def pids(self) -> list[int]:
        return [p.pid for p in (self.master, self.node) if p is not None]

    def _start(self, ports: Iterable[int]) -> None:
        """A master on the first port of ``ports`` that works, then the node; nothing left running on failure."""
        try:
            self.port, self.master = start_master(ports, self.root, self.timeout)
            self._start_node()
        except BaseException:
            self.stop_processes()
            raise

    def _start_node(self) -> None:
        spec = SimNodeSpec(master_uri=self.uri, map=self.map, sim=self.sim, topics=self.topics)
        argv = [sys.executable, "-m", "navga3c.ros.sim_node", spec.model_dump_json()]
        self.node = ChildProcess("simulator node", argv, ros_environ(self.uri, self.home), self.home / "sim.log")
        client = MasterClient(self.uri, timeout=0.5)
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            self.check()
            try:
                if client.param(READY_PARAM) == self.node.pid:
                    return
            except RosError:
                pass
            time.sleep(0.05)
        raise RosError(f"the simulator node did not come up within {self.timeout:g} s: {self.node.exit_report()}")

    def check(self) -> None:
        """Raise :class:`RosError` if the master or the simulator node has died (the env's watchdog)."""
        for process in (self.master, self.node):
            if process is not None and not process.alive():
                raise RosError(f"{process.exit_report()} (master {self.uri})")

    def restart(self) -> None:
        """Stop what is left, then a fresh master on the same port and a fresh simulator node."""
        self.stop_processes()
        self._start([self.port])

    def stop_processes(self) -> None:
        for process in (self.node, self.master):
            if process is not None:
                process.stop()

    def close(self) -> None:
        """Stop both processes and remove the temporary folder if this object made it."""
        self.stop_processes()
        if self._own_root:
            shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> RosSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
