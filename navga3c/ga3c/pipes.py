"""The transport between local processes (pipes and semaphores): :class:`PipeServerTransport`, the server's
end, and :class:`PipeAgentTransport`, each agent's (the Protocols of :mod:`navga3c.ga3c.link`)."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import queue
import threading
import time
from multiprocessing.connection import Connection, wait
from multiprocessing.context import SpawnContext
from typing import Any, cast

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


class PipeAgentTransport:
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

    def predict(self, obs: Observation, state: State, stop: StopEvent) -> Prediction | None:
        """The policy, value and next state for the robots' stacked ``obs``; None once ``stop`` is set."""
        if not self._send((REQUEST, (self.key, obs, state))):
            return None
        return wait_reply(self._replies, stop)

    def send_rollout(self, rollout: Rollout, stop: StopEvent) -> bool:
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


class PipeServerTransport(Inbox):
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

    def connect(self, key: int) -> PipeAgentTransport:
        """The end for a new agent; ``key`` must be unique over the run (a replacement gets a new key)."""
        inbox, outbox = self._ctx.Pipe(duplex=False)
        reply_reader, self._replies[key] = self._ctx.Pipe(duplex=False)
        if self._capacity:
            self._credits[key] = self._ctx.BoundedSemaphore(self._capacity)
        with self._lock:
            self._inboxes[key] = inbox
        return PipeAgentTransport(key, outbox, ReplyPipe(reply_reader), self._credits.get(key))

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
                self.route(kind, payload)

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
