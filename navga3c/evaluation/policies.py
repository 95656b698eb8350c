"""What chooses the actions of an evaluation fleet, one step for every robot at a time: a scripted baseline
(:class:`ScriptedPolicy`) or a trained network (:class:`NetworkPolicy`, which also measures its auxiliary
heads and shows what they predict, step by step, for the pictures of the paper's Fig. 4), either behind
the lidar safety shield (:class:`ShieldedPolicy`, :mod:`navga3c.envs.shield`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch

from navga3c.envs.baselines import Baseline
from navga3c.envs.shield import LidarShield, ShieldSettings
from navga3c.envs.signals import DEPTH_ROWS
from navga3c.ga3c.link import OBSERVATION_KEYS
from navga3c.model.aux_tasks import AuxTask
from navga3c.model.network import LSTMState, NavGA3CNet


@dataclass
class Episode:
    """One evaluation episode on one robot of the fleet: its index, its own action sampler, its reward and
    its poses (x, y, yaw) from the start."""

    index: int
    rng: np.random.Generator
    reward: float = 0.0
    poses: list[tuple[float, float, float]] = field(default_factory=list)


class FleetPolicy(Protocol):
    """Chooses the actions of every robot of an evaluation fleet, one step at a time."""

    def begin(self, robots: int) -> None:
        """A fleet of ``robots`` robots is about to be driven."""

    def start(self, robot: int) -> None:
        """A new episode begins on ``robot``."""

    def actions(
        self,
        envs: Sequence[Any],
        observations: list[dict[str, np.ndarray]],
        infos: list[dict[str, Any]],
        running: Sequence[Episode | None],
    ) -> list[int]:
        """An action for each robot (any action for robots whose ``running`` entry is None)."""

    def predictions(self, robot: int) -> dict[str, np.ndarray]:
        """What the policy's heads predicted for ``robot`` at the last :meth:`actions`, as uint8 pictures
        (auxiliary task name → picture); none for a scripted policy."""

    def metrics(self) -> dict[str, float]:
        """What the policy measured of itself over every step driven (``eval.json`` entries)."""


class ScriptedPolicy:
    """A scripted baseline (:mod:`navga3c.envs.baselines`) for every robot."""

    def __init__(self, baseline: Baseline) -> None:
        self.baseline = baseline

    def begin(self, robots: int) -> None:
        pass

    def start(self, robot: int) -> None:
        pass

    def actions(
        self,
        envs: Sequence[Any],
        observations: list[dict[str, np.ndarray]],
        infos: list[dict[str, Any]],
        running: Sequence[Episode | None],
    ) -> list[int]:
        return [
            0 if e is None else self.baseline(o, i, e.rng) for o, i, e in zip(observations, infos, running, strict=True)
        ]

    def predictions(self, robot: int) -> dict[str, np.ndarray]:
        return {}

    def metrics(self) -> dict[str, float]:
        return {}


class ShieldedPolicy:
    """Another policy's actions through the lidar safety shield, a :class:`~navga3c.envs.shield.LidarShield`
    per robot fed the step's ``info`` (scan and pose), set by ``settings``; measures how often it overrides
    (``shield_override_rate``: the share of steps driven with another action than the policy's)."""

    def __init__(self, policy: FleetPolicy, settings: ShieldSettings | None = None) -> None:
        self.policy, self.settings = policy, settings or ShieldSettings()
        self.shields: list[LidarShield] = []
        self.steps = self.overrides = 0

    def begin(self, robots: int) -> None:
        self.policy.begin(robots)
        self.shields = [LidarShield(self.settings) for _ in range(robots)]

    def start(self, robot: int) -> None:
        self.policy.start(robot)
        self.shields[robot].reset()

    def actions(
        self,
        envs: Sequence[Any],
        observations: list[dict[str, np.ndarray]],
        infos: list[dict[str, Any]],
        running: Sequence[Episode | None],
    ) -> list[int]:
        wanted = self.policy.actions(envs, observations, infos, running)
        driven = []
        for robot, (action, obs, info) in enumerate(zip(wanted, observations, infos, strict=True)):
            if running[robot] is None:
                driven.append(action)
                continue
            safe = self.shields[robot].drive(action, obs, info)
            self.steps += 1
            self.overrides += safe != action
            driven.append(safe)
        return driven

    def predictions(self, robot: int) -> dict[str, np.ndarray]:
        return self.policy.predictions(robot)

    def metrics(self) -> dict[str, float]:
        return {**self.policy.metrics(), "shield_override_rate": self.overrides / max(self.steps, 1)}


@dataclass(frozen=True)
class StepView:
    """What a network saw and predicted at one step of an episode: the panels of the paper's Fig. 4."""

    step: int
    camera: np.ndarray  # the RGB observation
    topdown: np.ndarray  # the map with the path so far and the predicted cell
    true_depth: np.ndarray  # the 4 × 16 depth label
    predicted_depth: np.ndarray | None  # the guessed label (a depth task's head), or None
    position_probabilities: np.ndarray | None  # over the grid cells (a position task's head), or None
    path_m: float


StepObserver = Callable[[StepView], None]


def batch_tensors(observations: list[dict[str, np.ndarray]], device: str) -> list[torch.Tensor]:
    """Observations of several robots as the network's (T=1, B=robots, ...) inputs."""
    return [torch.from_numpy(np.stack([obs[k] for obs in observations]))[None].to(device) for k in OBSERVATION_KEYS]


def _grid_distance(a: int, b: int, side: int) -> float:
    (ra, ca), (rb, cb) = divmod(a, side), divmod(b, side)
    return math.hypot(ra - rb, ca - cb)


class NetworkPolicy:
    """A trained network for every robot, one batched forward pass per step.

    Measures how well each auxiliary head guesses: the share of its cells right (its task's ``metric``)
    and, for a position task, how many grid cells off the guess is (its ``distance_metric``).
    ``on_step`` receives a :class:`StepView` of every step of episode 0, showing the first position task
    and the depth task of the LSTM (else of the encoder).

    :param net: the network (in eval mode)
    :param greedy: take the most likely action instead of sampling from the policy
    :param on_step: observer of episode 0's steps, or None
    :param device: the torch device of ``net``
    :param temperature: sample from softmax(logits / temperature): 1 is the policy as trained, below 1 nearer
        the most likely action (not used when ``greedy``)
    """

    def __init__(
        self, net: NavGA3CNet, greedy: bool, on_step: StepObserver | None, device: str, temperature: float = 1.0
    ) -> None:
        if not temperature > 0:
            raise ValueError(f"temperature {temperature:g}: must be above 0 (greedy for the most likely action)")
        self.net, self.greedy, self.on_step, self.device = net, greedy, on_step, device
        self.temperature = temperature
        self.state: LSTMState = net.initial_state(1, device)
        self.hits: dict[str, list[float]] = {task.metric: [] for task in net.aux_tasks}
        self.positions = [task for task in net.aux_tasks if task.view == "position"]
        self.grid_distances: dict[str, list[float]] = {str(task.distance_metric): [] for task in self.positions}
        depths = sorted((t for t in net.aux_tasks if t.view == "depth"), key=lambda t: t.source != "lstm")
        self.shown_depth: AuxTask | None = depths[0] if depths else None
        self._guesses: dict[str, np.ndarray] = {}
        self._probabilities: dict[str, np.ndarray] = {}

    def begin(self, robots: int) -> None:
        self.state = self.net.initial_state(robots, self.device)

    def start(self, robot: int) -> None:
        for part in self.state:
            part[robot] = 0.0

    def actions(
        self,
        envs: Sequence[Any],
        observations: list[dict[str, np.ndarray]],
        infos: list[dict[str, Any]],
        running: Sequence[Episode | None],
    ) -> list[int]:
        with torch.no_grad():  # not inference_mode: a robot's state rows are zeroed in place
            out, self.state = self.net(*batch_tensors(observations, self.device), self.state)
        probs = torch.softmax(out.logits[0].double() / self.temperature, -1).cpu().numpy()
        guesses = {name: logits[0].argmax(-1).cpu().numpy() for name, logits in out.aux.items()}  # (B, cells)
        self._guesses = guesses
        self._probabilities = {
            task.name: torch.softmax(out.aux[task.name][0, :, 0], -1).cpu().numpy() for task in self.positions
        }
        position_probs = self._probabilities[self.positions[0].name] if self.positions else None
        actions = []
        for robot, episode in enumerate(running):
            if episode is None:
                actions.append(0)
                continue
            info = infos[robot]
            for task in self.net.aux_tasks:
                self.hits[task.metric].append(float(np.mean(guesses[task.name][robot] == task.label(info))))
            for task in self.positions:
                side = math.isqrt(task.classes)
                guess, truth = int(guesses[task.name][robot, 0]), int(task.label(info)[0])
                self.grid_distances[str(task.distance_metric)].append(_grid_distance(guess, truth, side))
            if self.on_step is not None and episode.index == 0:
                self._show(
                    envs[robot], len(episode.poses) - 1, observations[robot], info, guesses, position_probs, robot
                )
            if self.greedy:
                actions.append(int(probs[robot].argmax()))
            else:
                actions.append(int(episode.rng.choice(len(probs[robot]), p=probs[robot] / probs[robot].sum())))
        return actions

    def _show(
        self,
        env: Any,
        step: int,
        obs: dict[str, np.ndarray],
        info: dict[str, Any],
        guesses: dict[str, np.ndarray],
        position_probs: np.ndarray | None,
        robot: int,
    ) -> None:
        assert self.on_step is not None
        true_depth = info["depth_label"]
        shown = self.shown_depth
        predicted_depth = None if shown is None else guesses[shown.name][robot].reshape(true_depth.shape)
        cell = None if not self.positions else int(guesses[self.positions[0].name][robot, 0])
        probabilities = None if position_probs is None else position_probs[robot]
        view = StepView(step, obs["rgb"], env.unwrapped.render(cell), true_depth, predicted_depth, probabilities,
                        float(info["path_m"]))  # fmt: skip
        self.on_step(view)

    def predictions(self, robot: int) -> dict[str, np.ndarray]:
        """Depth heads: the guessed class of each cell (rows × columns of the label, darker is nearer); position
        heads: the probability of each grid cell (side × side, brightest the likeliest); any other head: its
        guessed classes in a row."""
        pictures = {}
        for task in self.net.aux_tasks:
            if task.name in self._probabilities:
                side = math.isqrt(task.classes)
                probabilities = self._probabilities[task.name][robot].reshape(side, side)
                pictures[task.name] = (255 * probabilities / max(float(probabilities.max()), 1e-12)).astype(np.uint8)
            else:
                guess = self._guesses[task.name][robot]
                rows = DEPTH_ROWS if task.view == "depth" else 1
                scaled = 255 * guess.reshape(rows, -1) / max(task.classes - 1, 1)
                pictures[task.name] = scaled.astype(np.uint8)
        return pictures

    def metrics(self) -> dict[str, float]:
        """The mean of each head's measure over every step driven."""
        out = {metric: float(np.mean(hits)) for metric, hits in self.hits.items() if hits}
        out.update({metric: float(np.mean(d)) for metric, d in self.grid_distances.items() if d})
        return out
