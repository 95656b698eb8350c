"""ROS 2's multimaster: each simulator on its own ``ROS_DOMAIN_ID``, isolated by DDS itself.

:class:`Ros2Sim` starts ``python -m navga3c.ros2.sim_node`` for one domain (a domain another participant
on this machine already uses is refused, :func:`~navga3c.ros2.dds.domain_in_use`) as a
:class:`~navga3c.lifetime.ChildProcess` (it dies with its parent, is stopped by its process group, never by
name), notices when it dies (:meth:`Ros2Sim.check`) and starts it again on the same domain
(:meth:`Ros2Sim.restart`).
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from navga3c.lifetime import ChildProcess
from navga3c.ros2 import DdsError
from navga3c.ros2.dds import check_domain_id, require_free_domain
from navga3c.ros2.interface import Ros2Topics
from navga3c.ros2.sim_node import Ros2SimSpec
from navga3c.sim.maps import load_map
from navga3c.sim.scene import SimConfig


class Ros2Sim:
    """One simulator process on one DDS domain (see the module docstring)."""

    def __init__(
        self,
        domain: int,
        map: str | Path = "corridor",
        sim: SimConfig | None = None,
        topics: Ros2Topics | None = None,
        root: Path | None = None,
        timeout: float = 10.0,
    ) -> None:
        if not isinstance(map, str | Path):
            raise TypeError(f"map must be a shipped map name or a map file path (the node loads it), got {map!r}")
        load_map(map)  # a bad map is an error here, not in the node's log
        self.domain = check_domain_id(domain)
        self.map, self.sim, self.topics, self.timeout = str(map), sim or SimConfig(), topics or Ros2Topics(), timeout
        self._own_root = root is None
        self.root = Path(tempfile.mkdtemp(prefix="navga3c-ros2-")) if root is None else root
        self.root.mkdir(parents=True, exist_ok=True)
        self.node: ChildProcess | None = None
        try:
            self._start()
        except BaseException:
            self.close()
            raise

    def pids(self) -> list[int]:
        return [self.node.pid] if self.node is not None else []

    def _start(self) -> None:
        require_free_domain(self.domain)
        ready = self.root / f"ready-{self.domain}"
        ready.unlink(missing_ok=True)
        spec = Ros2SimSpec(domain=self.domain, map=self.map, sim=self.sim, topics=self.topics, ready_file=ready)
        argv = [sys.executable, "-m", "navga3c.ros2.sim_node", spec.model_dump_json()]
        log = self.root / f"sim-{self.domain}.log"
        self.node = ChildProcess("ROS 2 simulator", argv, {"ROS_DOMAIN_ID": str(self.domain)}, log)
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            self.check()
            if ready.is_file() and ready.read_text() == str(self.node.pid):
                return
            time.sleep(0.05)
        raise DdsError(f"the ROS 2 simulator did not come up within {self.timeout:g} s: {self.node.exit_report()}")

    def check(self) -> None:
        """Raise :class:`DdsError` if the simulator process has died (the env's watchdog)."""
        if self.node is not None and not self.node.alive():
            raise DdsError(f"{self.node.exit_report()} (ROS_DOMAIN_ID {self.domain})")

    def restart(self) -> None:
        """Stop what is left, then a fresh simulator on the same domain."""
        self.stop_processes()
        self._start()

    def stop_processes(self) -> None:
        if self.node is not None:
            self.node.stop()

    def close(self) -> None:
        """Stop the process and remove the temporary folder if this object made it."""
        self.stop_processes()
        if self._own_root:
            shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> Ros2Sim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
