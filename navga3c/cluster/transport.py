"""The agent ↔ server traffic over Ray, behind the same two ends as the local pipes (:mod:`navga3c.ga3c.link`).

An agent actor keeps what its agent sends in an outbox; the driver keeps one ``collect`` call in flight per
agent, which returns the outbox's messages as soon as the agent has asked for a prediction (or waits for
a rollout credit), so one tick of an agent's robots costs one round trip carrying their observations
(uint8 arrays, through Ray's object store) and one small ``deliver`` call carrying the prediction. At most
one request and ``rollout_capacity`` rollouts per agent are in flight, so the object store cannot fill up.
"""

from __future__ import annotations

import queue
import threading
from typing import Any

import ray
from ray.exceptions import RayError

from navga3c.ga3c.link import (
    EPISODE,
    POLL_SECONDS,
    REQUEST,
    ROLLOUT,
    EpisodeReport,
    Inbox,
    Observation,
    Prediction,
    Rollout,
    State,
    wait_credit,
    wait_reply,
)

Message = tuple[str, Any]


class RayAgentEnd:
    """An agent's end inside its actor: the agent loop puts messages into the outbox and waits on replies
    and credits; the actor's ``collect`` and ``deliver`` methods move them (see :meth:`take`, :meth:`give`).

    Pickled with its key and capacity only: the queues are made where it is unpickled, in the actor.
    """

    def __init__(self, key: int, capacity: int) -> None:
        self.key, self.capacity = key, capacity
        self._make_queues()

    def _make_queues(self) -> None:
        self._outbox: queue.Queue[Message] = queue.Queue()
        self._replies: queue.Queue[Prediction] = queue.Queue()
        self._credits = threading.BoundedSemaphore(self.capacity) if self.capacity else None
        self._flush = threading.Event()  # a request is waiting, or the agent waits for a credit

    def __getstate__(self) -> dict[str, int]:
        return {"key": self.key, "capacity": self.capacity}

    def __setstate__(self, state: dict[str, int]) -> None:
        self.key, self.capacity = state["key"], state["capacity"]
        self._make_queues()

    # -- the agent's side (AgentTransport) -----------------------------------------------------------
    def predict(self, obs: Observation, state: State, stop: Any) -> Prediction | None:
        self._outbox.put((REQUEST, (self.key, obs, state)))
        self._flush.set()
        return wait_reply(self._replies, stop)

    def send_rollout(self, rollout: Rollout, stop: Any) -> bool:
        if self._credits is not None and not self._credits.acquire(blocking=False):
            self._flush.set()  # the driver must take what is queued before a credit can come back
            if not wait_credit(self._credits, stop):
                return False
        self._outbox.put((ROLLOUT, (self.key, rollout)))
        return True

    def report_episode(self, report: EpisodeReport) -> None:
        self._outbox.put((EPISODE, report))

    def close(self) -> None:
        self._flush.set()

    # -- the actor's side ----------------------------------------------------------------------------
    def take(self, timeout: float) -> list[Message]:
        """Everything in the outbox, once a request is among it, the agent waits for a credit, or ``timeout``."""
        self._flush.wait(timeout)
        self._flush.clear()
        messages = []
        while True:
            try:
                messages.append(self._outbox.get_nowait())
            except queue.Empty:
                return messages

    def give(self, prediction: Prediction | None, credits: int) -> None:
        if prediction is not None:
            self._replies.put(prediction)
        for _ in range(credits):
            if self._credits is not None:
                self._credits.release()


class RayServerTransport(Inbox):
    """The driver's end: a pump thread keeps one ``collect`` call in flight per agent actor and sorts what
    comes back; a call that fails marks its agent dead (an actor or a node that died) for the launcher's
    handle to report."""

    def __init__(self, rollout_capacity: int = 0) -> None:
        super().__init__()
        self._capacity = rollout_capacity
        self._actors: dict[int, Any] = {}
        self._calls: dict[Any, int] = {}  # collect call in flight → agent key
        self._dead: dict[int, str] = {}
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._pump = threading.Thread(target=self._run, name="ray-pump", daemon=True)
        self._pump.start()

    def connect(self, key: int) -> RayAgentEnd:
        return RayAgentEnd(key, self._capacity)

    def attach(self, key: int, actor: Any) -> None:
        """Start collecting from agent ``key``'s actor."""
        with self._lock:
            self._actors[key] = actor
            self._calls[actor.collect.remote(POLL_SECONDS)] = key

    def disconnect(self, key: int) -> None:
        with self._lock:
            self._actors.pop(key, None)
            self._dead.pop(key, None)
            self._calls = {call: k for call, k in self._calls.items() if k != key}

    def dead(self, key: int) -> str | None:
        """Why agent ``key``'s actor is gone, or None while it runs (or waits for a node to be placed on)."""
        return self._dead.get(key)

    def _run(self) -> None:
        while not self._closed.is_set():
            with self._lock:
                calls = list(self._calls)
            if not calls:
                self._closed.wait(POLL_SECONDS)
                continue
            ready, _ = ray.wait(calls, num_returns=1, timeout=POLL_SECONDS)
            for call in ready:
                self._collected(call)

    def _collected(self, call: Any) -> None:
        with self._lock:
            key = self._calls.pop(call, None)
        if key is None:  # disconnected meanwhile
            return
        try:
            messages = ray.get(call)
        except RayError as error:
            with self._lock:
                if key in self._actors:
                    self._dead[key] = f"{type(error).__name__}: {' '.join(str(error).split())[:300]}"
            return
        for kind, payload in messages:
            self.sort(kind, payload)
        with self._lock:
            actor = self._actors.get(key)
            if actor is not None:
                self._calls[actor.collect.remote(POLL_SECONDS)] = key

    def reply(self, key: int, prediction: Prediction) -> None:
        actor = self._actors.get(key)
        if actor is not None:
            actor.deliver.remote(prediction, 0)

    def taken(self, key: int) -> None:
        actor = self._actors.get(key)
        if actor is not None:
            actor.deliver.remote(None, 1)

    def close(self) -> None:
        self._closed.set()
        self._pump.join(timeout=5 * POLL_SECONDS)
        with self._lock:
            self._actors.clear()
            self._calls.clear()
