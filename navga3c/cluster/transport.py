"""The agent ↔ server traffic over Ray, behind the same two ends as the local pipes (:mod:`navga3c.ga3c.link`).

An agent actor keeps what its agent sends in an outbox; the driver's ``collect`` call returns the outbox's
messages as soon as the agent has asked for a prediction (or waits for a rollout credit), and the next
call carries the prediction back, so one tick of an agent's robots costs one call: their observations
(uint8 arrays) one way, the prediction the other. At most one request and ``rollout_capacity`` rollouts
per agent are in flight, so the object store cannot fill up.
"""

from __future__ import annotations

import queue
import threading
from typing import Any

import ray
from ray.exceptions import RayError

from navga3c.ga3c.inbox import Inbox
from navga3c.ga3c.link import (
    EPISODE,
    POLL_SECONDS,
    REQUEST,
    ROLLOUT,
    EpisodeReport,
    Observation,
    Prediction,
    Rollout,
    State,
    StopEvent,
    wait_credit,
    wait_reply,
)

Message = tuple[str, Any]


class RayAgentTransport:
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
    def predict(self, obs: Observation, state: State, stop: StopEvent) -> Prediction | None:
        self._outbox.put((REQUEST, (self.key, obs, state)))
        self._flush.set()
        return wait_reply(self._replies, stop)

    def send_rollout(self, rollout: Rollout, stop: StopEvent) -> bool:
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
    """The driver's end. At most one ``collect`` call is in flight per agent actor; a pump thread, woken
    by each call's completion, sorts what comes back. When an agent's request is among it, the next call
    waits for the prediction and carries it (one call per tick); otherwise the agent waits for a rollout
    credit, or had nothing to send, and the next call goes at once. Credits ride on the next call, or go
    at once by ``deliver`` to an agent that may be waiting for one. A call that fails marks its agent dead
    (an actor or a node that died) for the launcher's handle to report."""

    def __init__(self, rollout_capacity: int = 0) -> None:
        super().__init__()
        self._capacity = rollout_capacity
        self._actors: dict[int, Any] = {}
        self._calls: dict[Any, int] = {}  # collect call in flight → agent key
        self._awaiting: set[int] = set()  # agents whose request is with the predictors (no call in flight)
        self._credit_waits: set[int] = set()  # agents whose last call came back without a request
        self._credits: dict[int, int] = {}  # rollouts taken, not yet told to their agent
        self._dead: dict[int, str] = {}
        self._done: queue.Queue[Any] = queue.Queue()  # calls that have come back, in that order
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._pump = threading.Thread(target=self._run, name="ray-pump", daemon=True)
        self._pump.start()

    def connect(self, key: int) -> RayAgentTransport:
        return RayAgentTransport(key, self._capacity)

    def attach(self, key: int, actor: Any) -> None:
        """Start collecting from agent ``key``'s actor."""
        with self._lock:
            self._actors[key] = actor
            self._call(key, None)

    def _call(self, key: int, prediction: Prediction | None) -> None:
        """The next ``collect`` of agent ``key`` (holding the lock), with its prediction and credits."""
        actor = self._actors.get(key)
        if actor is not None:
            call = actor.collect.remote(POLL_SECONDS, prediction, self._credits.pop(key, 0))
            self._calls[call] = key
            call.future().add_done_callback(lambda _, call=call: self._done.put(call))  # wakes the pump

    def disconnect(self, key: int) -> None:
        with self._lock:
            self._actors.pop(key, None)
            self._dead.pop(key, None)
            self._credits.pop(key, None)
            self._awaiting.discard(key)
            self._credit_waits.discard(key)
            self._calls = {call: k for call, k in self._calls.items() if k != key}

    def dead(self, key: int) -> str | None:
        """Why agent ``key``'s actor is gone, or None while it runs (or waits for a node to be placed on)."""
        return self._dead.get(key)

    def _run(self) -> None:
        while not self._closed.is_set():
            try:
                self._collected(self._done.get(timeout=POLL_SECONDS))
            except queue.Empty:
                continue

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
        asked = any(kind == REQUEST for kind, _ in messages)
        with self._lock:  # before the request reaches a predictor, whose reply must find the agent waiting
            if asked:
                self._awaiting.add(key)
                self._credit_waits.discard(key)
            else:
                self._credit_waits.add(key)
                self._call(key, None)
        for kind, payload in messages:
            self.route(kind, payload)

    def reply(self, key: int, prediction: Prediction) -> None:
        with self._lock:
            if key in self._awaiting:
                self._awaiting.discard(key)
                self._call(key, prediction)

    def taken(self, key: int) -> None:
        with self._lock:
            actor = self._actors.get(key)
            if actor is None:
                return
            if key in self._credit_waits:  # it may be blocked on this credit: tell it now
                actor.deliver.remote(1)
            else:
                self._credits[key] = self._credits.get(key, 0) + 1

    def close(self) -> None:
        self._closed.set()
        self._pump.join(timeout=5 * POLL_SECONDS)
        with self._lock:
            self._actors.clear()
            self._calls.clear()
