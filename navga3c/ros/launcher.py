"""ROS Multimaster (paper §II-B, Fig. 2): each agent's simulator behind its own ``rosmaster``.

:class:`RosSim` starts one ``rosmaster --core`` on a free loopback port (ports in use are skipped; a
master is ours only if it reports our child's pid) with its own ``ROS_HOME`` and log folder, and one
simulator node on it. Every process is started in its own session (``setsid``) with
``PR_SET_PDEATHSIG`` = SIGKILL, so none outlives the process that started it, even a SIGKILLed one; each
is stopped by its own process group id, never by name.

:class:`ManagedRosEnv` is what an agent process uses: a :class:`~navga3c.ros.env.RosNavEnv` on its own
:class:`RosSim`. When the master or the simulator dies (noticed by the env's watchdog or a timeout), the
step that failed ends the episode as truncated (``info["ros_error"]`` says why), and the next ``reset()``
starts a fresh master on the same port (rospy cannot change masters within a process) and a fresh
simulator node, reconnects, and training goes on.
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym

from navga3c.envs.base import make_sim_config
from navga3c.envs.fleets import SeparateRobots
from navga3c.lifetime import die_with_parent
from navga3c.ros import DEFAULT_BASE_PORT, RosError, robot_base_port
from navga3c.ros.env import RosNavEnv
from navga3c.ros.interface import Topics
from navga3c.ros.master import MasterClient, master_uri, ros_environ
from navga3c.ros.sim_node import READY_PARAM, SimNodeSpec
from navga3c.sim.map_sources import PROCEDURAL
from navga3c.sim.maps import load_map
from navga3c.sim.scene import SimConfig

MAX_PORT_TRIES = 50
STOP_TIMEOUT = 5.0

log = logging.getLogger(__name__)


class RosProcess:
    """A child process in its own session, killed with its parent, stopped by its process group."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_path: Path) -> None:
        self.name, self.log_path = name, log_path
        parent = os.getpid()
        with log_path.open("ab") as out:
            self.popen = subprocess.Popen(
                argv,
                env={**os.environ, **env},
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=lambda: die_with_parent(parent),
            )
        self.pid = self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def exit_report(self) -> str:
        """How the process ended and the end of its log."""
        code = self.popen.poll()
        how = "is still running" if code is None else f"exited with code {code}"
        report = f"the {self.name} (pid {self.pid}) {how}"
        tail = self.log_path.read_text(errors="replace").strip().splitlines()[-5:] if self.log_path.exists() else []
        return report + (f"; its log {self.log_path} ends: {' | '.join(tail)}" if tail else "")

    def stop(self) -> None:
        """SIGTERM to its process group, SIGKILL after ``STOP_TIMEOUT``; only while the leader is unreaped."""
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if self.popen.poll() is not None:
                return
            os.killpg(self.pid, sig)
            try:
                self.popen.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                continue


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


def _answers_as(uri: str, master: RosProcess, timeout: float) -> bool:
    """Wait until the master at ``uri`` answers: True if it is ``master``, False if it died or is another's."""
    client = MasterClient(uri, timeout=0.5)
    deadline = time.monotonic() + timeout
    while master.alive() and time.monotonic() < deadline:
        try:
            return client.pid() == master.pid
        except RosError:
            time.sleep(0.02)
    return False


def start_master(ports: Iterable[int], root: Path, timeout: float = 10.0) -> tuple[int, RosProcess]:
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
        master = RosProcess("ROS master", argv, ros_environ(uri, home), home / "master.log")
        if _answers_as(uri, master, timeout):
            return port, master
        master.stop()
        tried.append(port)
    raise RosError(f"could not start a ROS master on port(s) {tried or 'none free'}; see the logs in {root}")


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
        self.master: RosProcess | None = None
        self.node: RosProcess | None = None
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
        self.node = RosProcess("simulator node", argv, ros_environ(self.uri, self.home), self.home / "sim.log")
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


class ManagedRosEnv(gym.Wrapper):
    """A :class:`~navga3c.ros.env.RosNavEnv` on its own master and simulator, replaced when they die.

    Keyword arguments: ``base_port``, ``root`` (folder for ROS homes and logs; a temporary one by
    default), ``topics`` and ``timeout`` (seconds, every wait), and those of the navigation env
    (``sim``, ``image_size``, ``reward``, ``max_steps``, ``random_start``, ``render_mode``).
    ``restarts`` counts the recoveries.
    """

    def __init__(
        self,
        map: str | Path = "corridor",
        *,
        base_port: int = DEFAULT_BASE_PORT,
        root: Path | None = None,
        topics: Topics | None = None,
        timeout: float = 5.0,
        sim: SimConfig | dict[str, Any] | None = None,
        image_size: int | tuple[int, int] | None = None,
        **env_kwargs: Any,
    ) -> None:
        config = make_sim_config(sim, image_size)
        self.ros = RosSim(map, config, topics, base_port, root, timeout=max(timeout, 10.0))
        try:
            env = RosNavEnv(
                map,
                master_uri=self.ros.uri,
                topics=topics,
                timeout=timeout,
                watchdog=self.ros.check,
                home=self.ros.home,
                sim=config,
                **env_kwargs,
            )
        except BaseException:
            self.ros.close()
            raise
        super().__init__(env)
        self.restarts = 0
        self._failure: str | None = None
        self._last: tuple[Any, dict[str, Any]] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if self._failure is not None:
            self._recover()
        try:
            obs, info = self.env.reset(seed=seed, options=options)
        except RosError as err:
            self._failure = str(err)
            self._recover()
            obs, info = self.env.reset(seed=seed, options=options)
        self._last = obs, info
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._failure is not None:
            raise RuntimeError("the episode was truncated by a ROS failure: call reset()")
        try:
            self.ros.check()  # a dead master breaks nothing until the next connection: notice it now
            obs, reward, terminated, truncated, info = self.env.step(action)
        except RosError as err:
            if self._last is None:
                raise
            self._failure = str(err)
            log.warning("ROS environment on %s failed, episode truncated: %s", self.ros.uri, err)
            obs, info = self._last
            return obs, 0.0, False, True, {**info, "ros_error": self._failure}
        self._last = obs, info
        return obs, float(reward), terminated, truncated, info

    def _recover(self) -> None:
        log.warning("restarting the ROS master and simulator on %s after: %s", self.ros.uri, self._failure)
        self.ros.restart()
        env = self.env.unwrapped
        assert isinstance(env, RosNavEnv)
        env.connect()
        self.restarts += 1
        self._failure = None

    def close(self) -> None:
        try:
            self.env.close()
        finally:
            self.ros.close()


def ros_fleet(robots: int, first: int, map: str, **env_options: Any) -> SeparateRobots:
    """The ``ros`` simulator backend (:mod:`navga3c.envs.fleets`): robots ``first`` … each a simulator behind
    its own ROS master (the paper's ROS multimaster), each restarted on a fresh master if it dies."""
    if "," in map or map == PROCEDURAL or Path(map).is_dir():
        raise ValueError(f"the ros backend drives one map, not {map!r}")
    ports = [robot_base_port(first + i) for i in range(robots)]
    return SeparateRobots([ManagedRosEnv(map, base_port=port, **env_options) for port in ports])
