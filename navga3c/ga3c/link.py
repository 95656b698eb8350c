"""Agent ↔ server traffic: prediction requests and replies, rollouts and episode reports (docs/architecture.md).

Everything agents and server exchange passes through the two ends of a transport: :class:`AgentTransport`
(the agent's, picklable into an agent process) and :class:`ServerTransport` (the predictors', trainers'
and run loop's). This module's :class:`ServerLink` and :class:`AgentLink` are the transport between local
processes (pipes and queues); another transport (agents on other machines) implements the same two
Protocols without touching agents, predictors, trainers or the model. Every wait has a timeout, so no
side can hang on a peer that died or a run that is stopping.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import queue
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.context import SpawnContext
from typing import Any, Protocol, cast

import numpy as np

State = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # h1, c1, h2, c2: one robot (n,) or several (R, n)
Observation = dict[str, np.ndarray]  # one robot's observation, or several robots' stacked on a first axis
OBSERVATION_KEYS = ("rgb", "prev_reward", "velocity", "prev_action")  # in the order the network takes them
POLL_SECONDS = 0.2
REQUEST, ROLLOUT, EPISODE = "request", "rollout", "episode"  # what an agent sends


@dataclass
class Prediction:
    """The replies for the R robots of one request."""

    probs: np.ndarray  # (R, actions) float32
    values: np.ndarray  # (R,) float32
    state: State  # (R, n) each: the LSTM state after these observations
    version: int  # optimiser steps of the weights that made it


@dataclass
class Rollout:
    """Up to ``unroll`` consecutive steps of one agent within one episode, time-major."""

    rgb: np.ndarray  # (T, H, W, 3) uint8
    prev_reward: np.ndarray  # (T, 1)
    velocity: np.ndarray  # (T, 2)
    prev_action: np.ndarray  # (T, actions) one-hot
    actions: np.ndarray  # (T,) int64
    rewards: np.ndarray  # (T,)
    labels: dict[str, np.ndarray]  # auxiliary task name → (T, cells) int64, the labels of each step's observation
    versions: np.ndarray  # (T,) weights version of each step's prediction
    initial_state: State  # LSTM state before the first step
    bootstrap: float  # V of the state after the last step; 0 if the episode ended there
    robot: int = 0  # which robot (see EpisodeReport.agent)

    def __len__(self) -> int:
        return len(self.actions)


@dataclass
class EpisodeReport:
    """One finished episode: its return and navigation metrics (see :mod:`navga3c.envs.metrics`)."""

    agent: int  # the robot: agent key × robots per agent + its index in the agent
    reward: float
    steps: int
    path_m: float
    max_displacement_m: float
    coverage_cells: int
    collided: bool


class AgentTransport(Protocol):
    """An agent's end of the traffic (``stop``: anything with ``is_set()``)."""

    def predict(self, obs: Observation, state: State, stop: Any) -> Prediction | None:
        """The policy, value and next state for the robots' stacked ``obs``; None once ``stop`` is set."""

    def send_rollout(self, rollout: Rollout, stop: Any) -> bool:
        """Hand in a rollout (waiting while the trainers are too far behind); False once ``stop`` is set."""

    def report_episode(self, report: EpisodeReport) -> None: ...

    def close(self) -> None:
        """Let the agent exit: what is still queued goes soon or not at all."""


class ServerTransport(Protocol):
    """The server's end: one :class:`AgentTransport` per agent, and the requests, rollouts and episode
    reports of all of them."""

    def connect(self, key: int) -> AgentTransport:
        """The end for a new agent; ``key`` is unique over the run (a replacement gets a new key)."""

    def disconnect(self, key: int) -> None:
        """Forget an agent: what it sends from now on is dropped."""

    def requests(self, max_batch: int, timeout: float) -> list[tuple[int, Observation, State]]: ...

    def reply(self, key: int, prediction: Prediction) -> None: ...

    def rollout(self, timeout: float) -> Rollout | None: ...

    def episodes(self) -> list[EpisodeReport]: ...

    def close(self) -> None: ...


def wait_reply(replies: Any, stop: Any) -> Prediction | None:
    """The next prediction from ``replies`` (a queue), or None once ``stop`` is set."""
    while not stop.is_set():
        try:
            return replies.get(timeout=POLL_SECONDS)
        except queue.Empty:
            continue
    return None


def wait_credit(credits: Any | None, stop: Any) -> bool:
    """Take one of an agent's rollout credits (a semaphore; None: no limit); False once ``stop`` is set."""
    while not stop.is_set():
        if credits is None or credits.acquire(timeout=POLL_SECONDS):
            return True
    return False


class ReplyPipe:
    """The reading end of an agent's reply pipe, read like a queue (:func:`wait_reply`)."""

    def __init__(self, connection: Connection) -> None:
        self.connection = connection

    def get(self, timeout: float) -> Prediction:
        if self.connection.poll(timeout):
            try:
                return self.connection.recv()
            except EOFError:  # the server closed its end: nothing more will come
                time.sleep(timeout)
        raise queue.Empty


class AgentLink:
    """An agent's end: ask for predictions, hand in rollouts and episode reports.

    Everything the agent sends goes through a pipe of its own, so an agent killed in the middle of a message
    breaks only its own pipe (a queue shared by all agents would be left locked or half-written for the
    others); replies come on a pipe of its own, written by the predictor that made them (an agent has at
    most one request waiting, so a reply never waits for room in the pipe). A sender thread, started in
    the agent process, pickles and writes the messages, so the agent steps its robots while its rollouts
    drain.
    """

    def __init__(self, key: int, outbox: Connection, replies: ReplyPipe, credits: Any | None) -> None:
        self.key = key
        self._outbox, self._replies, self._credits = outbox, replies, credits
        self._pending: queue.Queue[tuple[str, Any] | None] | None = None
        self._sender: threading.Thread | None = None
        self._broken = False

    def _send(self, message: tuple[str, Any]) -> bool:
        """Queue ``message`` for the sender thread; False once the server has closed its end."""
        if self._pending is None:
            self._pending = queue.Queue()
            self._sender = threading.Thread(target=self._feed, args=(self._pending,), name="link-sender", daemon=True)
            self._sender.start()
        if not self._broken:
            self._pending.put(message)
        return not self._broken

    def _feed(self, pending: queue.Queue[tuple[str, Any] | None]) -> None:
        while (message := pending.get()) is not None:
            try:
                self._outbox.send(message)
            except OSError:  # the server closed its end: the run is over
                self._broken = True
                return

    def predict(self, obs: Observation, state: State, stop: Any) -> Prediction | None:
        """The policy, value and next state for the robots' stacked ``obs``; None once ``stop`` is set."""
        if not self._send((REQUEST, (self.key, obs, state))):
            return None
        return wait_reply(self._replies, stop)

    def send_rollout(self, rollout: Rollout, stop: Any) -> bool:
        """Hand in a rollout, waiting while this agent has no credit (backpressure: it never runs more than
        its credits ahead of the trainers); False once ``stop`` is set."""
        return wait_credit(self._credits, stop) and self._send((ROLLOUT, (self.key, rollout)))

    def report_episode(self, report: EpisodeReport) -> None:
        self._send((EPISODE, report))

    def handed_over(self) -> None:
        """Close the server's copies of the agent's ends once the agent process has its own, so that the
        server reads the end of the pipe (and a reply fails at once) when the agent dies."""
        self._outbox.close()
        self._replies.connection.close()

    def close(self) -> None:
        """Let the agent process exit: what is still queued goes within a second or not at all."""
        if self._pending is not None and self._sender is not None:
            self._pending.put(None)
            self._sender.join(timeout=1.0)
        self._outbox.close()
        self._replies.connection.close()


class Inbox:
    """What all agents sent, sorted for the server: prediction requests (taken in batches by predictors),
    rollouts (by trainers) and episode reports (by the run loop). A transport's server end fills it with
    :meth:`sort` and is told by :meth:`taken` that one of an agent's rollouts went to a trainer."""

    def __init__(self) -> None:
        self._requests: queue.Queue[tuple[int, Observation, State]] = queue.Queue()
        self._rollouts: queue.Queue[tuple[int, Rollout]] = queue.Queue()
        self._episodes: queue.Queue[EpisodeReport] = queue.Queue()

    def sort(self, kind: str, payload: Any) -> None:
        """Route one message from an agent to the queue of whoever takes it."""
        destinations: dict[str, queue.Queue[Any]] = {
            REQUEST: self._requests, ROLLOUT: self._rollouts, EPISODE: self._episodes
        }  # fmt: skip
        destinations[kind].put(payload)

    def requests(self, max_batch: int, timeout: float) -> list[tuple[int, Observation, State]]:
        """Wait up to ``timeout`` for one request, then take whatever else is queued, up to ``max_batch`` requests."""
        try:
            batch = [self._requests.get(timeout=timeout)]
        except queue.Empty:
            return []
        while len(batch) < max_batch:
            try:
                batch.append(self._requests.get_nowait())
            except queue.Empty:
                break
        return batch

    def rollout(self, timeout: float) -> Rollout | None:
        try:
            key, rollout = self._rollouts.get(timeout=timeout)
        except queue.Empty:
            return None
        self.taken(key)
        return rollout

    def taken(self, key: int) -> None:
        """One of agent ``key``'s rollouts went to a trainer: it may hand in another one."""

    def episodes(self) -> list[EpisodeReport]:
        reports = []
        while True:
            try:
                reports.append(self._episodes.get_nowait())
            except queue.Empty:
                return reports


class ServerLink(Inbox):
    """The server's end: batches of prediction requests, replies, rollouts and episode reports.

    One reader thread takes every agent's messages off its pipe as they come and sorts them into the
    requests, rollouts and episode reports that predictors, trainers and the run loop take.
    """

    def __init__(self, ctx: SpawnContext | None = None, rollout_capacity: int = 0) -> None:
        """``rollout_capacity``: most rollouts of one agent waiting for the trainers (0: no limit). Each
        agent has credits of its own, so an agent killed with rollouts in flight takes only its own along."""
        super().__init__()
        self._ctx = ctx or mp.get_context("spawn")
        self._replies: dict[int, Any] = {}
        self._capacity = rollout_capacity
        self._credits: dict[int, Any] = {}
        self._inboxes: dict[int, Connection] = {}
        self._retired: list[Connection] = []
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, name="link-reader", daemon=True)
        self._reader.start()

    def connect(self, key: int) -> AgentLink:
        """A link for a new agent; ``key`` must be unique over the run (a replacement gets a new key)."""
        inbox, outbox = self._ctx.Pipe(duplex=False)
        reply_reader, self._replies[key] = self._ctx.Pipe(duplex=False)
        if self._capacity:
            self._credits[key] = self._ctx.BoundedSemaphore(self._capacity)
        with self._lock:
            self._inboxes[key] = inbox
        return AgentLink(key, outbox, ReplyPipe(reply_reader), self._credits.get(key))

    def disconnect(self, key: int) -> None:
        """Forget an agent: what it sends from now on and replies to requests it left behind are dropped."""
        self._credits.pop(key, None)
        with self._lock:
            inbox = self._inboxes.pop(key, None)
            if inbox is not None:
                self._retired.append(inbox)  # closed by the reader, which may be waiting on it
        replies = self._replies.pop(key, None)
        if replies is not None:
            replies.close()

    def _read(self) -> None:
        """The reader thread: sort every agent's messages, drop the pipes of agents that died."""
        while not self._closed.is_set():
            with self._lock:
                for inbox in self._retired:
                    inbox.close()
                self._retired.clear()
                keys = {inbox: key for key, inbox in self._inboxes.items()}
            if not keys:
                self._closed.wait(POLL_SECONDS)
                continue
            ready = cast(list[Connection], wait(list(keys), timeout=POLL_SECONDS))  # wait() returns what it was given
            for inbox in ready:
                try:
                    kind, payload = inbox.recv()
                except (EOFError, OSError):  # the agent died, perhaps in the middle of a message
                    with self._lock:
                        if self._inboxes.get(keys[inbox]) is inbox:
                            del self._inboxes[keys[inbox]]
                    inbox.close()
                    continue
                self.sort(kind, payload)

    def reply(self, key: int, prediction: Prediction) -> None:
        replies = self._replies.get(key)
        if replies is not None:
            with contextlib.suppress(OSError):  # the agent died, or was disconnected meanwhile
                replies.send(prediction)

    def taken(self, key: int) -> None:
        credits = self._credits.get(key)
        if credits is not None:
            credits.release()

    def close(self) -> None:
        """Stop reading (after the agents have stopped) and drop every agent's pipes."""
        self._closed.set()
        self._reader.join(timeout=5 * POLL_SECONDS)
        for key in list(self._replies):
            self.disconnect(key)
        for inbox in self._retired:
            inbox.close()
        self._retired.clear()
