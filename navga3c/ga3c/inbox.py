"""What every server end of a transport shares: the messages of all agents, routed to whoever takes them."""

from __future__ import annotations

import queue
from typing import Any

from navga3c.ga3c.link import EPISODE, REQUEST, ROLLOUT, EpisodeReport, Observation, Rollout, State


class Inbox:
    """What all agents sent, sorted for the server: prediction requests (taken in batches by predictors),
    rollouts (by trainers) and episode reports (by the run loop). A transport's server end fills it with
    :meth:`route` and is told by :meth:`taken` that one of an agent's rollouts went to a trainer."""

    def __init__(self) -> None:
        self._requests: queue.Queue[tuple[int, Observation, State]] = queue.Queue()
        self._rollouts: queue.Queue[tuple[int, Rollout]] = queue.Queue()
        self._episodes: queue.Queue[EpisodeReport] = queue.Queue()

    def route(self, kind: str, payload: Any) -> None:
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
