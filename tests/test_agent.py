"""The agent's LSTM-state and rollout handling, with a real environment, link and predictor in one process."""

import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from navga3c.envs.fleets import RobotFleet, SeparateRobots
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.ga3c.agent import Agent, robot_streams
from navga3c.ga3c.config import ShieldTraining, TrainConfig
from navga3c.ga3c.pipes import PipeServerTransport
from navga3c.ga3c.stats import Stats
from navga3c.ga3c.workers import Predictor, SharedModel
from navga3c.model.aux_tasks import tasks_of
from navga3c.model.network import LSTMState

WALL_AHEAD = """name: wall-ahead
cell_size: 0.4
wall_height: 1.0
legend:
  W: [0.5, 0.5, 0.5]
grid: |
  WWWWW
  W.>WW
  W...W
  WWWWW
"""


def collect(
    fleet: RobotFleet | SeparateRobots,
    unroll: int,
    rollouts: int,
    reports: int = 0,
    shield: ShieldTraining | None = None,
):
    """Run the agent loop over a fleet against a real predictor until ``rollouts`` rollouts arrived; then wait
    (up to 10 s) for ``reports`` episode reports, which trail their rollouts through the agent's sender thread.
    Behind a ``shield`` the robot has the spins in place."""
    config = TrainConfig(model="d2p", image_size=32, spin_in_place=shield is not None)
    torch.manual_seed(0)
    shared = SharedModel(config, torch.device("cpu"))
    link = PipeServerTransport()
    agent_link = link.connect(0)
    errors = []
    predictor = Predictor("predictor-0", shared, link, 4, Stats(), lambda name, err: errors.append(err))
    predictor.start()
    stop = threading.Event()
    got = []

    def consume():  # the trainer's side; the agent loop runs here, in the thread that owns the GL context
        while len(got) < rollouts:
            rollout = link.rollout(timeout=30)
            if rollout is None:
                break
            got.append(rollout)
        stop.set()

    consumer = threading.Thread(target=consume)
    consumer.start()
    Agent(fleet, 0, 0, unroll, tasks_of(config.aux), agent_link, stop, shield).run()
    consumer.join(timeout=10)
    predictor.stop_event.set()
    predictor.join(timeout=10)
    assert not errors and len(got) == rollouts
    episodes, deadline = link.episodes(), time.monotonic() + 10
    while len(episodes) < reports and time.monotonic() < deadline:
        time.sleep(0.05)
        episodes += link.episodes()
    return shared.net, got, episodes


def _final_state(net, rollout) -> LSTMState:
    def t(a):
        return torch.from_numpy(a)[:, None]

    state = LSTMState(*(torch.from_numpy(s)[None] for s in rollout.initial_state))
    with torch.no_grad():
        inputs = (rollout.rgb, rollout.prev_reward, rollout.velocity, rollout.prev_action, rollout.goal)
        out, final = net(*(t(x) for x in inputs), state)
    return out, final


@pytest.mark.parametrize("robots", [1, 3])
def test_state_is_carried_between_rollouts_and_zeroed_at_episode_end(robots: int):
    fleet = RobotFleet(robots, "corridor", image_size=32, max_steps=7)  # one robot: the fleet of one
    net, got, reports = collect(fleet, unroll=3, rollouts=6 * robots, reports=2 * robots)
    assert sorted({r.robot for r in got}) == list(range(robots))
    for robot in range(robots):
        rollouts = [r for r in got if r.robot == robot]
        assert [len(r) for r in rollouts][:6] == [3, 3, 1, 3, 3, 1], "rollouts are cut at the episode end"
        check_robot(net, rollouts[:6])
    assert sorted(r.robot for r in reports) == sorted(list(range(robots)) * 2)
    assert {r.steps for r in reports} == {7} and not any(r.collided for r in reports)
    if robots > 1:
        assert not np.array_equal(got[0].actions, got[1].actions), "robots sample their own actions"
    fleet.close()


def check_robot(net, rollouts) -> None:
    starts = [0, 3]
    for i, rollout in enumerate(rollouts):
        is_zero = all(not s.any() for s in rollout.initial_state)
        assert is_zero == (i in starts), f"rollout {i} starts {'an' if i in starts else 'inside an'} episode"
    for before, after in zip(rollouts, rollouts[1:], strict=False):
        if not all(not s.any() for s in after.initial_state):
            out, final = _final_state(net, before)
            for carried, computed in zip(after.initial_state, final, strict=True):
                np.testing.assert_allclose(carried, computed[0].numpy(), rtol=1e-4, atol=1e-5)
            # The bootstrap of a rollout cut by length is V of the next step's observation.
            next_out, _ = _final_state(net, after)
            assert before.bootstrap == pytest.approx(next_out.value[0, 0].item(), rel=1e-4, abs=1e-5)
    assert rollouts[2].bootstrap != 0, "a truncated episode bootstraps from V"
    # prev_action of the first step of an episode is all zeros; later steps carry the taken action.
    assert rollouts[0].prev_action[0].sum() == 0
    np.testing.assert_array_equal(rollouts[0].prev_action[1].argmax(), rollouts[0].actions[0])


def test_a_collision_ends_the_rollout_with_zero_bootstrap(tmp_path: Path):
    path = tmp_path / "wall.yaml"
    path.write_text(WALL_AHEAD)
    env = MujocoNavEnv(path, image_size=32, max_steps=100)
    _, rollouts, reports = collect(SeparateRobots([env]), unroll=10, rollouts=2, reports=1)
    for rollout in rollouts:
        assert len(rollout) < 10 and rollout.bootstrap == 0.0
        assert rollout.rewards[-1] == -env.reward_config.collision_penalty
    assert reports[0].collided
    env.close()


def test_behind_a_training_shield_the_robot_keeps_off_the_wall_and_the_policy_pays_for_each_override(tmp_path: Path):
    path = tmp_path / "wall.yaml"
    path.write_text(WALL_AHEAD)
    env = MujocoNavEnv(path, image_size=32, max_steps=40, spin_in_place=True)
    penalty = 0.5  # more than any step of the wander reward earns or loses without a collision
    shield = ShieldTraining(enabled=True, override_penalty=penalty)
    _, rollouts, reports = collect(SeparateRobots([env]), unroll=10, rollouts=4, reports=1, shield=shield)
    assert not reports[0].collided and reports[0].steps == 40, "the wall ahead is never hit"
    chosen = np.concatenate([r.actions for r in rollouts])
    driven = np.concatenate([r.prev_action for r in rollouts]).argmax(axis=1)[1:]  # each step's, seen a step later
    rewards = np.concatenate([r.rewards for r in rollouts])
    overridden = chosen[:-1] != driven
    assert overridden.any(), "the policy asked to drive into the wall and the shield turned it"
    assert overridden.sum() <= reports[0].overrides <= overridden.sum() + 1, "the last step's is seen by no rollout"
    assert np.all(rewards[:-1][overridden] < 0.1 - penalty) and np.all(rewards[:-1][~overridden] > -0.2)
    env.close()


def test_the_action_sampler_and_each_robot_draw_from_streams_of_their_own():
    seeds = robot_streams(7, robots=3)
    assert len(set(seeds)) == 4 and seeds == robot_streams(7, robots=3)
    first_draws = [np.random.default_rng(seed).random() for seed in seeds]
    assert len(set(first_draws)) == 4, "no two streams start alike"
    env = MujocoNavEnv(image_size=16)
    env.reset(seed=seeds[1])
    assert env.np_random.random() != np.random.default_rng(seeds[0]).random(), "robot 0 is not the sampler"
    env.close()
