"""Where agents run: a launcher starts an agent (:func:`navga3c.ga3c.agent.run_agent` with its
:class:`~navga3c.ga3c.agent.AgentSpec` and its end of the transport) and gives the server a handle to
watch and stop it. :class:`ProcessLauncher` runs each agent as a local process (spawned, so it has its
own OpenGL context and no copy of the server's threads); a launcher for other machines implements the
same two Protocols.

A transport and its launcher come as a pair, an :class:`AgentRuntime`, registered under a name with
:func:`register_transport`: ``processes`` (pipes to local processes, the default) and ``ray`` (actors on a
Ray cluster, :func:`navga3c.cluster.agents.ray_agents`, registered by ``import navga3c``).
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.context import SpawnContext
from typing import Any, Protocol

from navga3c.ga3c.agent import AgentSpec, run_agent
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.link import AgentTransport, ServerTransport, StopEvent
from navga3c.ga3c.pipes import PipeServerTransport
from navga3c.registry import Registry


class AgentHandle(Protocol):
    key: int

    def alive(self) -> bool: ...

    def stopping(self) -> bool:
        """Whether it was asked to stop."""

    def request_stop(self) -> None: ...

    def join(self, timeout: float) -> bool:
        """Wait up to ``timeout`` for it to end; True if it has, else it is killed (it is ours)."""

    def end(self) -> None:
        """End a failed agent now (it is ours): its process, or its actor and the CPUs it holds, is gone."""

    def problem(self) -> str | None:
        """Why it cannot start (say, nowhere to place it for too long), or None."""

    def describe(self) -> str:
        """Who it is and how it ended, for the log."""


class AgentLauncher(Protocol):
    def start(self, spec: AgentSpec, link: AgentTransport) -> AgentHandle: ...


class SharedStopFlag:
    """An agent process's stop flag: one byte of shared memory, set by the server, read by the agent, with no
    lock. A ``multiprocessing.Event`` has one, which an agent killed while reading it (``SIGKILL``, the OOM
    killer) leaves held: the server's next look at that agent's event, to replace it or to stop it, would
    wait for ever."""

    def __init__(self, ctx: SpawnContext) -> None:
        self._flag = ctx.RawValue(ctypes.c_bool, False)

    def is_set(self) -> bool:
        return bool(self._flag.value)

    def set(self) -> None:
        self._flag.value = True


class ProcessHandle:
    def __init__(self, key: int, process: Any, stop: StopEvent) -> None:
        self.key, self.process, self._stop = key, process, stop

    @property
    def pid(self) -> int | None:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.is_alive()

    def stopping(self) -> bool:
        return self._stop.is_set()

    def request_stop(self) -> None:
        self._stop.set()

    def join(self, timeout: float) -> bool:
        self.process.join(timeout=timeout)
        if self.process.is_alive():
            self.process.kill()  # our own child, which did not stop in time
            self.process.join(timeout=timeout)
            return False
        return True

    def end(self) -> None:
        self.join(timeout=1.0)

    def problem(self) -> str | None:
        return None

    def describe(self) -> str:
        return f"agent {self.key} (pid {self.process.pid}) exited with code {self.process.exitcode}"


class ProcessLauncher:
    """Each agent a spawned local process that dies with the server (``PR_SET_PDEATHSIG``)."""

    def __init__(self, ctx: SpawnContext | None = None) -> None:
        self.ctx = ctx or mp.get_context("spawn")

    def start(self, spec: AgentSpec, link: AgentTransport) -> ProcessHandle:
        stop = SharedStopFlag(self.ctx)
        process = self.ctx.Process(
            target=run_agent, args=(spec, link, stop, os.getpid()), name=f"navga3c-agent-{spec.key}", daemon=True
        )
        process.start()
        handed_over = getattr(link, "handed_over", None)
        if handed_over is not None:  # a pipe's sending end now lives in the agent process only
            handed_over()
        return ProcessHandle(spec.key, process, stop)


@dataclass
class AgentRuntime:
    """What a run's agents run on: the server's end of a transport and the launcher that starts agents at
    its other end."""

    transport: ServerTransport
    launcher: AgentLauncher


RuntimeFactory = Callable[..., AgentRuntime]  # (config, **options) → AgentRuntime


def local_processes(config: TrainConfig) -> AgentRuntime:
    """Agents as spawned local processes over pipes; at most ``rollout_credits`` rollouts of an agent wait
    for the trainers (then it waits instead of the policy lag growing)."""
    ctx = mp.get_context("spawn")
    return AgentRuntime(PipeServerTransport(ctx, rollout_capacity=config.rollout_credits), ProcessLauncher(ctx))


TRANSPORTS: Registry[RuntimeFactory] = Registry("agent transport", {"processes": local_processes})


def register_transport(name: str, factory: RuntimeFactory | str) -> None:
    """Make ``name`` a way to run a run's agents.

    :param name: the transport's name (``make_transport(name, config)``)
    :param factory: ``factory(config, **options)`` returns the :class:`AgentRuntime` of a run with that
        :class:`~navga3c.ga3c.config.TrainConfig`; or ``"module:function"``, imported when first used
    """
    TRANSPORTS.register(name, factory)


def make_transport(name: str, config: TrainConfig, **options: Any) -> AgentRuntime:
    """The agent runtime ``name`` for a run of ``config`` (``options`` go to its factory), to pass to
    :class:`~navga3c.ga3c.server.GA3C`.

    :raises ValueError: no transport of that name
    """
    return TRANSPORTS.get(name)(config, **options)
