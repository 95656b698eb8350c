"""Agent ↔ server traffic, what it carries and the ends it passes through (docs/architecture.md): prediction
requests and replies, rollouts and episode reports.

Everything agents and server exchange passes through the two ends of a transport: :class:`AgentTransport`
(the agent's, picklable into an agent process) and :class:`ServerTransport` (the predictors', trainers'
and run loop's). :mod:`navga3c.ga3c.pipes` is the transport between local processes,
:mod:`navga3c.cluster.transport` the one to Ray actors; a transport is registered with its launcher
(:func:`navga3c.ga3c.launch.register_transport`). Every wait has a timeout, so no side can hang on a peer
that died or a run that is stopping.
"""

from __future__ import annotations

import queue
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

State = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # h1, c1, h2, c2: one robot (n,) or several (R, n)
Observation = dict[str, np.ndarray]  # one robot's observation, or several robots' stacked on a first axis
OBSERVATION_KEYS = ("rgb", "prev_reward", "velocity", "prev_action", "goal")  # in the order the network takes them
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
    goal: np.ndarray  # (T, goal size): the task's goal input (none for the wander task: (T, 0))
    actions: np.ndarray  # (T,) int64
    rewards: np.ndarray  # (T,)
    labels: dict[str, np.ndarray]  # auxiliary task name → (T, cells) int64, the labels of each step's observation
    versions: np.ndarray  # (T,) weights version of each step's prediction
    behaviour_probs: np.ndarray  # (T,) float32 μ(a_t | x_t): the acting policy's probability of each action taken
    initial_state: State  # LSTM state before the first step
    bootstrap: float  # V of the state after the last step; 0 if the episode ended there
    robot: int = 0  # which robot of the run (see EpisodeReport.robot)

    def __len__(self) -> int:
        return len(self.actions)


@dataclass
class EpisodeReport:
    """One finished episode: its return and navigation metrics (see :mod:`navga3c.envs.metrics`); PointNav's
    ``success`` and ``spl`` too (None for the wander task), and how often a training shield overrode it."""

    robot: int  # the robot of the run: its agent's first robot number + its index in the agent
    reward: float
    steps: int
    path_m: float
    max_displacement_m: float
    coverage_cells: int
    collided: bool
    success: bool | None = None
    spl: float | None = None
    overrides: int | None = None  # steps the lidar safety shield drove another action than the policy's (None: none)


class StopEvent(Protocol):
    """What tells an agent's loop to stop: a ``threading.Event``, or for an agent process a lock-free
    :class:`navga3c.ga3c.launch.SharedStopFlag`."""

    def is_set(self) -> bool: ...

    def set(self) -> None: ...


class AgentTransport(Protocol):
    """An agent's end of the traffic."""

    def predict(self, obs: Observation, state: State, stop: StopEvent) -> Prediction | None:
        """The policy, value and next state for the robots' stacked ``obs``; None once ``stop`` is set."""

    def send_rollout(self, rollout: Rollout, stop: StopEvent) -> bool:
        """Hand in a rollout (waiting while the trainers are too far behind); False once ``stop`` is set."""

    def report_episode(self, report: EpisodeReport) -> None:
        """Hand in a finished episode's report (for the run's statistics; never waits)."""

    def close(self) -> None:
        """Let the agent exit: what is still queued goes soon or not at all."""


class ServerTransport(Protocol):
    """The server's end: one :class:`AgentTransport` per agent, and the requests, rollouts and episode
    reports of all of them."""

    def connect(self, key: int) -> AgentTransport:
        """The end for a new agent; ``key`` is unique over the run (a replacement gets a new key)."""

    def disconnect(self, key: int) -> None:
        """Forget an agent: what it sends from now on is dropped."""

    def requests(self, max_batch: int, timeout: float) -> list[tuple[int, Observation, State]]:
        """Up to ``max_batch`` waiting prediction requests (agent key, observations, states); [] after ``timeout``."""

    def reply(self, key: int, prediction: Prediction) -> None:
        """Send agent ``key`` the prediction for its request (dropped if it is gone)."""

    def rollout(self, timeout: float) -> Rollout | None:
        """The next rollout for a trainer, or None after ``timeout``."""

    def episodes(self) -> list[EpisodeReport]:
        """Every episode report that came since the last call."""

    def close(self) -> None:
        """Stop carrying traffic (after the agents have stopped)."""


def wait_reply(replies: Any, stop: StopEvent) -> Prediction | None:
    """The next prediction from ``replies`` (a queue), or None once ``stop`` is set."""
    while not stop.is_set():
        try:
            return replies.get(timeout=POLL_SECONDS)
        except queue.Empty:
            continue
    return None


def wait_credit(credits: Any | None, stop: StopEvent) -> bool:
    """Take one of an agent's rollout credits (a semaphore; None: no limit); False once ``stop`` is set."""
    while not stop.is_set():
        if credits is None or credits.acquire(timeout=POLL_SECONDS):
            return True
    return False
