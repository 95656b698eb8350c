"""GA3C agents as Ray actors: the launcher that places them on a cluster's nodes and the handles the server
watches them by (the Protocols of :mod:`navga3c.ga3c.launch`).

Each actor reserves ``agent_cpus`` CPUs of a node (default 1: an agent steps its robots in one thread) and
runs the same agent loop as a local agent process, in a thread of its own, with a
:class:`~navga3c.cluster.transport.RayAgentTransport`. The actors belong to the driver's job, so they end with
it however it ends; the server ends one whose loop failed (giving its CPUs back) and replaces it, or one
that died with its node, through this launcher, and Ray places the replacement on a node with CPUs
free, or as soon as one joins; one that no node takes within ``PLACEMENT_SECONDS`` ends the run with a
message naming the resources it waited for.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from typing import Any

import ray

from navga3c.cluster.transport import Message, RayAgentTransport, RayServerTransport
from navga3c.ga3c.agent import AgentSpec, agent_loop
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.launch import AgentRuntime
from navga3c.ga3c.link import AgentTransport, Prediction

STOP_SECONDS = 5.0
PLACEMENT_SECONDS = 120.0  # an agent actor not placed on a node by then ends the run


class AgentFailed(RuntimeError):
    """The agent loop inside an actor raised; the message is its traceback."""


class AgentActor:
    """One agent on a node: its loop runs in a thread; the driver calls ``collect`` and ``deliver``."""

    def __init__(self, spec: AgentSpec, end: RayAgentTransport) -> None:
        self._end = end
        self._stop = threading.Event()
        self._error: str | None = None
        self._thread = threading.Thread(target=self._run_loop, args=(spec,), name="agent", daemon=True)
        self._thread.start()

    def _run_loop(self, spec: AgentSpec) -> None:
        try:
            agent_loop(spec, self._end, self._stop)
        except BaseException:
            self._error = traceback.format_exc()
            self._end.close()

    def collect(self, timeout: float, prediction: Prediction | None = None, credits: int = 0) -> list[Message]:
        """Hand the agent its prediction and credits, then take what it sends (see RayAgentTransport.take)."""
        self._end.give(prediction, credits)
        messages = self._end.take(timeout)
        if self._error is not None and not messages:
            raise AgentFailed(self._error)
        return messages

    def deliver(self, credits: int) -> None:
        """Hand the agent rollout credits while a ``collect`` waits."""
        self._end.give(None, credits)

    def where(self) -> tuple[str, int]:
        """The id of the Ray node this actor runs on, and its process id there."""
        return ray.get_runtime_context().get_node_id(), os.getpid()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=STOP_SECONDS)


RemoteAgent = ray.remote(AgentActor)


class RayAgentHandle:
    def __init__(self, key: int, actor: Any, transport: RayServerTransport, resources: dict[str, float]) -> None:
        self.key, self.actor, self._transport, self.resources = key, actor, transport, resources
        self._stopped: Any = None
        self._placement: Any = actor.where.remote()  # ready once the actor runs on a node (then None)
        self._started = time.monotonic()

    def alive(self) -> bool:
        return self._transport.dead(self.key) is None

    def stopping(self) -> bool:
        return self._stopped is not None

    def request_stop(self) -> None:
        if self._stopped is None:
            self._stopped = self.actor.stop.remote()

    def join(self, timeout: float) -> bool:
        """Wait for the agent loop to end, then end the actor (its process goes back to Ray)."""
        self.request_stop()
        ready, _ = ray.wait([self._stopped], timeout=timeout)
        ray.kill(self.actor, no_restart=True)
        return bool(ready)

    def end(self) -> None:
        ray.kill(self.actor, no_restart=True)

    def problem(self) -> str | None:
        if self._placement is None or time.monotonic() - self._started < PLACEMENT_SECONDS:
            return None
        if ray.wait([self._placement], timeout=0)[0]:
            self._placement = None
            return None
        available = ray.available_resources()
        free = {name: available.get(name, 0.0) for name in self.resources}
        return (
            f"agent {self.key} (Ray actor {self.actor._actor_id.hex()[:12]}) waited {PLACEMENT_SECONDS:.0f} s for "
            f"a node with {self.resources} free; the cluster has {free} free"
        )

    def where(self) -> tuple[str, int]:
        """The node id and process id of the actor (waiting until it is placed)."""
        return ray.get(self.actor.where.remote())

    @property
    def pid(self) -> int:
        return self.where()[1]

    def describe(self) -> str:
        why = self._transport.dead(self.key) or "ended"
        return f"agent {self.key} (Ray actor {self.actor._actor_id.hex()[:12]}): {why}"


class RayLauncher:
    """Starts each agent as a Ray actor reserving ``agent_cpus`` CPUs, wired to ``transport``."""

    def __init__(self, transport: RayServerTransport, agent_cpus: float = 1.0) -> None:
        self.transport, self.agent_cpus = transport, agent_cpus

    def start(self, spec: AgentSpec, link: AgentTransport) -> RayAgentHandle:
        if not isinstance(link, RayAgentTransport):
            raise TypeError(f"Ray agents talk through RayServerTransport's ends, not {type(link).__name__}")
        actor = RemoteAgent.options(
            num_cpus=self.agent_cpus, max_concurrency=4, max_restarts=0, name=f"navga3c-agent-{spec.key}"
        ).remote(spec, link)
        self.transport.attach(spec.key, actor)
        return RayAgentHandle(spec.key, actor, self.transport, {"CPU": float(self.agent_cpus)})


def ray_agents(config: TrainConfig, agent_cpus: float = 1.0) -> AgentRuntime:
    """The ``ray`` transport: a run's agents as Ray actors reserving ``agent_cpus`` CPUs each, at most
    ``config.rollout_credits`` rollouts of one waiting (the driver must be connected to the cluster)."""
    transport = RayServerTransport(config.rollout_credits)
    return AgentRuntime(transport, RayLauncher(transport, agent_cpus))
