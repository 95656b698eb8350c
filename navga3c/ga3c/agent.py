"""GA3C agent process: drives several robots, asks the predictors for their actions in one request, hands
rollouts to the trainers.

Each robot is an independent environment; the agent steps them together (embedded: physics robot by
robot, then all cameras in one render pass) and sends all their observations in one prediction request,
so the cost of a round trip to the predictors and of a read-back from OpenGL is shared by the robots of a
process and the predictors see larger batches. The agent carries each robot's
LSTM state: it sends it with each request, stores it at the start of each rollout, and zeroes it when
an episode ends. A rollout never spans two episodes: it is cut at the episode end, so the
trainers pad the short ones and mask the padding.
"""

from __future__ import annotations

import signal
from typing import Any

import gymnasium as gym
import numpy as np

from navga3c.envs.nav_env import RobotFleet, SeparateRobots, StepResult
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.link import AgentLink, EpisodeReport, Observation, Rollout, State
from navga3c.lifetime import die_with_parent
from navga3c.model import LSTM1_SIZE, LSTM2_SIZE

ROS_BASE_PORT, ROS_PORTS_PER_AGENT = 11411, 10


def zero_state(robots: int) -> State:
    z1, z2 = np.zeros((robots, LSTM1_SIZE), np.float32), np.zeros((robots, LSTM2_SIZE), np.float32)
    return z1, z1.copy(), z2, z2.copy()


def make_robots(config: TrainConfig, first: int) -> RobotFleet | SeparateRobots:
    """The robots ``first``, ``first + 1``, ... of an agent (numbers unique in the run): a fleet in the
    embedded simulator, or simulators each behind its own ROS master (the paper's ROS multimaster), each
    restarted on a fresh master if it dies."""
    options = {
        "image_size": config.image_size,
        "max_steps": config.max_steps,
        "random_start": config.random_start,
        "reward": config.reward,
    }
    if config.backend == "ros":
        from navga3c.ros.launcher import ManagedRosEnv  # imports rospy: only for the ROS backend

        ports = [ROS_BASE_PORT + ROS_PORTS_PER_AGENT * (first + i) for i in range(config.robots_per_agent)]
        return SeparateRobots([ManagedRosEnv(config.map, base_port=port, **options) for port in ports])
    return RobotFleet(config.robots_per_agent, config.map, **options)


def sample_actions(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row of ``probs`` (R, actions), by inverse transform sampling."""
    cdf = np.cumsum(probs, axis=1, dtype=np.float64)
    u = rng.random(len(probs)) * cdf[:, -1]
    return np.minimum((cdf < u[:, None]).sum(axis=1), probs.shape[1] - 1)


class _RolloutBuffer:
    """The steps of one robot's rollout in preallocated arrays."""

    def __init__(self, robot: int, initial_state: State, unroll: int, obs: Observation, depth_cells: int) -> None:
        self.robot, self.initial_state = robot, initial_state
        self.length = 0
        self.obs = {k: np.empty((unroll, *v.shape), v.dtype) for k, v in obs.items()}
        self.actions = np.empty(unroll, np.int64)
        self.rewards = np.empty(unroll, np.float32)
        self.depth = np.empty((unroll, depth_cells), np.int64)
        self.position = np.empty(unroll, np.int64)
        self.versions = np.empty(unroll, np.int64)

    def add(self, obs: Observation, action: int, reward: float, info: dict[str, Any], version: int) -> None:
        t = self.length
        for k, v in obs.items():
            self.obs[k][t] = v
        self.actions[t], self.rewards[t], self.versions[t] = action, reward, version
        self.depth[t] = info["depth_label"].reshape(-1)
        self.position[t] = info["position_label"]
        self.length += 1

    def build(self, bootstrap: float) -> Rollout:
        n = self.length
        return Rollout(
            rgb=self.obs["rgb"][:n],
            prev_reward=self.obs["prev_reward"][:n],
            velocity=self.obs["velocity"][:n],
            prev_action=self.obs["prev_action"][:n],
            actions=self.actions[:n],
            rewards=self.rewards[:n],
            depth=self.depth[:n],
            position=self.position[:n],
            versions=self.versions[:n],
            initial_state=self.initial_state,
            bootstrap=float(bootstrap),
            robot=self.robot,
        )


class _Robot:
    """One robot of an agent: its environment, current observation, rollout and episode so far."""

    def __init__(self, env: gym.Env, robot: int, seed: int, unroll: int) -> None:
        self.env, self.robot, self.unroll = env, robot, unroll
        self.obs, self.info = env.reset(seed=seed)
        self._depth_cells = self.info["depth_label"].size
        self.episode_reward, self.episode_length = 0.0, 0
        self.buffer = self.new_buffer(zero_state(1))

    def new_buffer(self, state: State) -> _RolloutBuffer:
        return _RolloutBuffer(self.robot, tuple(s[0].copy() for s in state), self.unroll, self.obs, self._depth_cells)

    def restart(self) -> None:
        self.obs, self.info = self.env.reset()
        self.episode_reward, self.episode_length = 0.0, 0
        self.buffer = self.new_buffer(zero_state(1))


def _row(state: State, i: int) -> State:
    return tuple(s[i : i + 1] for s in state)  # type: ignore[return-value]


def _stack(observations: list[Observation]) -> Observation:
    return {k: np.stack([o[k] for o in observations]) for k in observations[0]}


def run_agent(key: int, seed: int, config: TrainConfig, link: AgentLink, stop: Any, server: int) -> None:
    """The agent's main loop, until ``stop`` is set (the entry point of the process the ``server`` pid started)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the server stops us
    die_with_parent(server)
    first = key * config.robots_per_agent
    fleet = make_robots(config, first)
    rng = np.random.default_rng(seed)
    try:
        _loop(fleet, rng, seed, config.unroll, link, stop, first)
    finally:
        link.close()
        fleet.close()


def _loop(
    fleet: RobotFleet | SeparateRobots,
    rng: np.random.Generator,
    seed: int,
    unroll: int,
    link: AgentLink,
    stop: Any,
    first: int,
) -> None:
    """Step the fleet's robots (``first``, ``first + 1``, ...) in lockstep: one prediction request per tick."""
    robots = [_Robot(env, first + i, seed + i, unroll) for i, env in enumerate(fleet.envs)]
    state = zero_state(len(robots))
    while not stop.is_set():
        prediction = link.predict(_stack([r.obs for r in robots]), state, stop)
        if prediction is None:
            return
        for i, robot in enumerate(robots):
            if robot.buffer.length == unroll:  # cut by length: V of this observation bootstraps it
                if not link.send_rollout(robot.buffer.build(prediction.values[i]), stop):
                    return
                robot.buffer = robot.new_buffer(_row(state, i))
        actions = sample_actions(prediction.probs, rng)
        state = tuple(s.copy() for s in prediction.state)  # type: ignore[assignment]
        results = fleet.step(actions.tolist())
        for i, (robot, result) in enumerate(zip(robots, results, strict=True)):
            if not _record(robot, int(actions[i]), result, prediction.version, state, i, link, stop):
                return
            if robot.episode_length == 0:  # the episode ended: the robot starts again from zero state
                for s in state:
                    s[i] = 0


def _record(
    robot: _Robot, action: int, result: StepResult, version: int, state: State, i: int, link: AgentLink, stop: Any
) -> bool:
    """Record the step of ``robot`` (row ``i`` of ``state``); hand in its rollout and episode report if the
    episode ended. False once stopping."""
    next_obs, reward, terminated, truncated, next_info = result
    robot.buffer.add(robot.obs, action, reward, robot.info, version)
    robot.obs, robot.info = next_obs, next_info
    robot.episode_reward += reward
    robot.episode_length += 1
    if not (terminated or truncated):
        return True
    bootstrap = 0.0
    if not terminated:  # cut by the step limit: V of the last observation bootstraps it
        last = link.predict(_stack([robot.obs]), _row(state, i), stop)
        if last is None:
            return False
        bootstrap = float(last.values[0])
    if not link.send_rollout(robot.buffer.build(bootstrap), stop):
        return False
    info = robot.info
    link.report_episode(
        EpisodeReport(
            robot.robot,
            robot.episode_reward,
            robot.episode_length,
            info["path_m"],
            info["max_displacement_m"],
            info["coverage_cells"],
            bool(info["collision"]),
        )
    )
    robot.restart()
    return True
