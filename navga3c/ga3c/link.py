"""Agent ↔ server traffic: prediction requests and replies, rollouts and episode reports (DESIGN §1).

Everything agents and server exchange passes through :class:`AgentLink` (agent side, picklable into an
agent process) and :class:`ServerLink` (server side), so another transport (shared memory, agents on
other machines) replaces this module without touching agents, predictors, trainers or the model.
Every wait has a timeout, so no side can hang on a peer that died or a run that is stopping.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
from dataclasses import dataclass
from multiprocessing.context import SpawnContext
from typing import Any

import numpy as np

State = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # h1, c1, h2, c2: one robot (n,) or several (R, n)
Observation = dict[str, np.ndarray]  # one robot's observation, or several robots' stacked on a first axis
OBSERVATION_KEYS = ("rgb", "prev_reward", "velocity", "prev_action")  # in the order the network takes them
POLL_SECONDS = 0.2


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
    depth: np.ndarray  # (T, 64) int64, the depth label of each step's observation
    position: np.ndarray  # (T,) int64
    versions: np.ndarray  # (T,) weights version of each step's prediction
    initial_state: State  # LSTM state before the first step
    bootstrap: float  # V of the state after the last step; 0 if the episode ended there
    robot: int = 0  # which robot (see EpisodeReport.agent)

    def __len__(self) -> int:
        return len(self.actions)


@dataclass
class EpisodeReport:
    agent: int  # the robot: agent key × robots per agent + its index in the agent
    reward: float
    length: int
    distance: float
    collision: bool


class AgentLink:
    """An agent's end: ask for predictions, hand in rollouts and episode reports."""

    def __init__(
        self, key: int, requests: Any, replies: Any, rollouts: Any, episodes: Any, credits: Any | None
    ) -> None:
        self.key = key
        self._requests, self._replies, self._rollouts, self._episodes = requests, replies, rollouts, episodes
        self._credits = credits

    def predict(self, obs: Observation, state: State, stop: Any) -> Prediction | None:
        """The policy, value and next state for the robots' stacked ``obs``; None once ``stop`` is set."""
        self._requests.put((self.key, obs, state))
        while not stop.is_set():
            try:
                return self._replies.get(timeout=POLL_SECONDS)
            except queue.Empty:
                continue
        return None

    def send_rollout(self, rollout: Rollout, stop: Any) -> bool:
        """Hand in a rollout, waiting while the trainers' queue is full (backpressure: agents never run
        more than the queue's capacity ahead of the trainers); False once ``stop`` is set."""
        while not stop.is_set():
            if self._credits is None or self._credits.acquire(timeout=POLL_SECONDS):
                self._rollouts.put((self.key, rollout))
                return True
        return False

    def report_episode(self, report: EpisodeReport) -> None:
        self._episodes.put(report)

    def close(self) -> None:
        """Let the agent process exit without waiting for unread messages to be flushed."""
        for q in (self._requests, self._replies, self._rollouts, self._episodes):
            q.cancel_join_thread()


class ServerLink:
    """The server's end: batches of prediction requests, replies, rollouts and episode reports."""

    def __init__(self, ctx: SpawnContext | None = None, rollout_capacity: int = 0) -> None:
        """``rollout_capacity``: most rollouts of one agent waiting for the trainers (0: no limit). Each
        agent has credits of its own, so an agent killed with rollouts in flight takes only its own along."""
        self._ctx = ctx or mp.get_context("spawn")
        self._requests = self._ctx.Queue()
        self._rollouts = self._ctx.Queue()
        self._episodes = self._ctx.Queue()
        self._replies: dict[int, Any] = {}
        self._capacity = rollout_capacity
        self._credits: dict[int, Any] = {}

    def connect(self, key: int) -> AgentLink:
        """A link for a new agent; ``key`` must be unique over the run (a replacement gets a new key)."""
        self._replies[key] = self._ctx.Queue()
        if self._capacity:
            self._credits[key] = self._ctx.BoundedSemaphore(self._capacity)
        credits = self._credits.get(key)
        return AgentLink(key, self._requests, self._replies[key], self._rollouts, self._episodes, credits)

    def disconnect(self, key: int) -> None:
        """Forget an agent: replies to requests it left behind are dropped."""
        self._credits.pop(key, None)
        reply_queue = self._replies.pop(key, None)
        if reply_queue is not None:
            reply_queue.cancel_join_thread()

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

    def reply(self, key: int, prediction: Prediction) -> None:
        reply_queue = self._replies.get(key)
        if reply_queue is not None:
            reply_queue.put(prediction)

    def rollout(self, timeout: float) -> Rollout | None:
        try:
            key, rollout = self._rollouts.get(timeout=timeout)
        except queue.Empty:
            return None
        credits = self._credits.get(key)
        if credits is not None:
            credits.release()  # the agent may hand in another one
        return rollout

    def episodes(self) -> list[EpisodeReport]:
        reports = []
        while True:
            try:
                reports.append(self._episodes.get_nowait())
            except queue.Empty:
                return reports

    def close(self) -> None:
        for key in list(self._replies):
            self.disconnect(key)
        for q in (self._requests, self._rollouts, self._episodes):
            q.cancel_join_thread()
            q.close()
