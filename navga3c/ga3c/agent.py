"""GA3C agent process: drives several robots, asks the predictors for their actions in one request, hands
rollouts to the trainers.

Each robot is an independent environment; the agent steps them together (embedded: physics robot by
robot, then all cameras in one render pass) and sends all their observations in one prediction request,
so the cost of a round trip to the predictors and of a read-back from OpenGL is shared by the robots of a
process and the predictors see larger batches. The agent carries each robot's
LSTM state: it sends it with each request, stores it at the start of each rollout, and zeroes it when
an episode ends. A rollout never spans two episodes: it is cut at the episode end, so the
trainers pad the short ones and mask the padding. With the config's ``shield`` enabled each robot drives
through its own lidar safety shield (:class:`~navga3c.ga3c.config.ShieldTraining`): the rollout keeps the
action the policy chose and its probability, the step's reward less the override penalty where the shield
drove another.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from navga3c.envs.fleets import Fleet, FleetFactory, StepResult
from navga3c.envs.shield import LidarShield
from navga3c.ga3c.config import ShieldTraining, TrainConfig
from navga3c.ga3c.link import AgentTransport, EpisodeReport, Observation, Rollout, State, StopEvent
from navga3c.lifetime import die_with_parent
from navga3c.model import LSTM1_SIZE, LSTM2_SIZE
from navga3c.model.aux_tasks import AuxTask


def zero_state(robots: int) -> State:
    z1, z2 = np.zeros((robots, LSTM1_SIZE), np.float32), np.zeros((robots, LSTM2_SIZE), np.float32)
    return z1, z1.copy(), z2, z2.copy()


@dataclass
class AgentSpec:
    """What an agent process is to do: its key in the run, its seed (its sampler's and robots' streams are
    spawned from it: :func:`robot_streams`), the run's config, the auxiliary tasks whose labels its
    rollouts carry and the backend's fleet factory (both resolved from their registries by the server and
    pickled by reference, so an agent process needs no registration of its own)."""

    key: int
    seed: int
    config: TrainConfig
    tasks: list[AuxTask]
    backend: FleetFactory

    @property
    def first_robot(self) -> int:
        return self.key * self.config.robots_per_agent

    def make_fleet(self) -> Fleet:
        """Its robots on the run's simulator backend."""
        config = self.config
        return self.backend(
            config.robots_per_agent,
            self.first_robot,
            config.map,
            sim=config.sim,
            max_steps=config.max_steps,
            random_start=config.random_start,
            reward=config.reward,
            map_every=config.map_every,
            task=config.task,
            pointnav=config.pointnav,
            spin_in_place=config.spin_in_place,
        )


def robot_streams(seed: int, robots: int) -> list[int]:
    """Independent seeds, from one: the action sampler's first, then each robot's environment's."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(robots + 1)]


def sample_actions(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row of ``probs`` (R, actions), by inverse transform sampling."""
    cdf = np.cumsum(probs, axis=1, dtype=np.float64)
    u = rng.random(len(probs)) * cdf[:, -1]
    return np.minimum((cdf < u[:, None]).sum(axis=1), probs.shape[1] - 1)


class _RolloutBuffer:
    """The steps of one robot's rollout in preallocated arrays, with the labels of its auxiliary ``tasks``."""

    def __init__(self, robot: int, initial_state: State, unroll: int, obs: Observation, tasks: list[AuxTask]) -> None:
        self.robot, self.initial_state, self.tasks = robot, initial_state, tasks
        self.length = 0
        self.obs = {k: np.empty((unroll, *v.shape), v.dtype) for k, v in obs.items()}
        self.actions = np.empty(unroll, np.int64)
        self.rewards = np.empty(unroll, np.float32)
        self.labels = {task.name: np.empty((unroll, task.cells), np.int64) for task in tasks}
        self.versions = np.empty(unroll, np.int64)
        self.behaviour_probs = np.empty(unroll, np.float32)

    def add(
        self, obs: Observation, action: int, probability: float, reward: float, info: dict[str, Any], version: int
    ) -> None:
        t = self.length
        for k, v in obs.items():
            self.obs[k][t] = v
        self.actions[t], self.rewards[t], self.versions[t] = action, reward, version
        self.behaviour_probs[t] = probability
        for task in self.tasks:
            self.labels[task.name][t] = task.label(info)
        self.length += 1

    def build(self, bootstrap: float) -> Rollout:
        n = self.length
        return Rollout(
            rgb=self.obs["rgb"][:n],
            prev_reward=self.obs["prev_reward"][:n],
            velocity=self.obs["velocity"][:n],
            prev_action=self.obs["prev_action"][:n],
            goal=self.obs["goal"][:n],
            actions=self.actions[:n],
            rewards=self.rewards[:n],
            labels={name: labels[:n] for name, labels in self.labels.items()},
            versions=self.versions[:n],
            behaviour_probs=self.behaviour_probs[:n],
            initial_state=self.initial_state,
            bootstrap=float(bootstrap),
            robot=self.robot,
        )


class _Robot:
    """One robot of an agent: its environment, current observation, rollout and episode so far."""

    def __init__(
        self, env: gym.Env, robot: int, seed: int, unroll: int, tasks: list[AuxTask], shield: LidarShield | None
    ) -> None:
        self.env, self.robot, self.unroll, self.tasks, self.shield = env, robot, unroll, tasks, shield
        self.obs, self.info = env.reset(seed=seed)
        self.episode_reward, self.episode_length, self.overrides = 0.0, 0, 0
        self.buffer = self.new_buffer(zero_state(1))

    def new_buffer(self, state: State) -> _RolloutBuffer:
        return _RolloutBuffer(self.robot, tuple(s[0].copy() for s in state), self.unroll, self.obs, self.tasks)

    def restart(self) -> None:
        self.obs, self.info = self.env.reset()
        self.episode_reward, self.episode_length, self.overrides = 0.0, 0, 0
        self.buffer = self.new_buffer(zero_state(1))
        if self.shield is not None:
            self.shield.reset()

    def driven(self, action: int) -> int:
        """The action the robot drives for the policy's ``action``: the shield's, where it has one."""
        return action if self.shield is None else self.shield.drive(action, self.obs, self.info)

    def report(self) -> EpisodeReport:
        info = self.info
        return EpisodeReport(
            self.robot,
            self.episode_reward,
            self.episode_length,
            info["path_m"],
            info["max_displacement_m"],
            info["coverage_cells"],
            bool(info["collision"]),
            info.get("success"),
            info.get("spl"),
            None if self.shield is None else self.overrides,
        )


def _row(state: State, i: int) -> State:
    return tuple(s[i : i + 1] for s in state)  # type: ignore[return-value]


def _stack(observations: list[Observation]) -> Observation:
    return {k: np.stack([o[k] for o in observations]) for k in observations[0]}


def run_agent(spec: AgentSpec, link: AgentTransport, stop: StopEvent, server: int) -> None:
    """An agent process's entry point (started by the process of pid ``server``): step until ``stop`` is set."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the server stops us
    die_with_parent(server)
    agent_loop(spec, link, stop)


def agent_loop(spec: AgentSpec, link: AgentTransport, stop: StopEvent) -> None:
    """Build the agent's fleet and step it until ``stop`` is set (wherever the agent runs)."""
    fleet = spec.make_fleet()
    try:
        config = spec.config
        Agent(fleet, spec.seed, spec.first_robot, config.unroll, spec.tasks, link, stop, config.shield).run()
    finally:
        link.close()
        fleet.close()


class Agent:
    """Steps a fleet's robots (numbered ``first``, ``first + 1``, ...) in lockstep, one prediction request per
    tick, and hands in their rollouts and episode reports through ``link`` until ``stop`` is set; each robot
    behind a lidar safety shield where ``shield`` is enabled."""

    def __init__(
        self,
        fleet: Fleet,
        seed: int,
        first: int,
        unroll: int,
        tasks: list[AuxTask],
        link: AgentTransport,
        stop: StopEvent,
        shield: ShieldTraining | None = None,
    ) -> None:
        self.fleet, self.unroll, self.link, self.stop = fleet, unroll, link, stop
        shield = shield or ShieldTraining()
        self.override_penalty, shielded = shield.override_penalty, shield.enabled
        sampler, *robot_seeds = robot_streams(seed, len(fleet.envs))
        self.rng = np.random.default_rng(sampler)
        self.robots = [
            _Robot(env, first + i, robot_seed, unroll, tasks, LidarShield(shield.settings) if shielded else None)
            for i, (env, robot_seed) in enumerate(zip(fleet.envs, robot_seeds, strict=True))
        ]
        self.state = zero_state(len(self.robots))

    def run(self) -> None:
        link, stop = self.link, self.stop
        while not stop.is_set():
            prediction = link.predict(_stack([r.obs for r in self.robots]), self.state, stop)
            if prediction is None:
                return
            for i, robot in enumerate(self.robots):
                if robot.buffer.length == self.unroll:  # cut by length: V of this observation bootstraps it
                    if not link.send_rollout(robot.buffer.build(prediction.values[i]), stop):
                        return
                    robot.buffer = robot.new_buffer(_row(self.state, i))
            actions = sample_actions(prediction.probs, self.rng)
            driven = [robot.driven(int(action)) for robot, action in zip(self.robots, actions, strict=True)]
            self.state = tuple(s.copy() for s in prediction.state)  # type: ignore[assignment]
            results = self.fleet.step(driven)
            for i, (robot, result) in enumerate(zip(self.robots, results, strict=True)):
                action = int(actions[i])
                overridden = driven[i] != action
                robot.overrides += overridden
                probability, penalty = float(prediction.probs[i, action]), self.override_penalty * overridden
                if not self._record(robot, action, probability, result, prediction.version, i, penalty):
                    return
                if robot.episode_length == 0:  # the episode ended: the robot starts again from zero state
                    for s in self.state:
                        s[i] = 0

    def _record(
        self, robot: _Robot, action: int, probability: float, result: StepResult, version: int, i: int, penalty: float
    ) -> bool:
        """Record the step of ``robot`` (row ``i`` of the state), its reward less ``penalty``; hand in its
        rollout and episode report if the episode ended. False once stopping."""
        next_obs, reward, terminated, truncated, next_info = result
        reward -= penalty
        robot.buffer.add(robot.obs, action, probability, reward, robot.info, version)
        robot.obs, robot.info = next_obs, next_info
        robot.episode_reward += reward
        robot.episode_length += 1
        if not (terminated or truncated):
            return True
        bootstrap = 0.0
        if not terminated:  # cut by the step limit: V of the last observation bootstraps it
            last = self.link.predict(_stack([robot.obs]), _row(self.state, i), self.stop)
            if last is None:
                return False
            bootstrap = float(last.values[0])
        if not self.link.send_rollout(robot.buffer.build(bootstrap), self.stop):
            return False
        self.link.report_episode(robot.report())
        robot.restart()
        return True
