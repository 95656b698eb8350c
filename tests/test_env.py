import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pydantic import ValidationError

from navga3c.envs import DEFAULT_ENV_ID, env_id
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.envs.signals import DEPTH_BIN_EDGES, depth_cells, depth_label, position_label
from navga3c.envs.tasks import ACTIONS
from navga3c.sim.maps import MapError, load_map, shipped_maps


@pytest.mark.parametrize("name", shipped_maps())
def test_gymnasium_checker_passes_for_every_shipped_map(name: str):
    env = gym.make(env_id(name), image_size=32, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings count as failures
        check_env(env.unwrapped, skip_render_check=False)
    obs, info = env.reset(seed=1)
    assert obs["rgb"].shape == (32, 32, 3) and obs["rgb"].std() > 5, "camera sees a scene"
    top = env.render()
    assert top.ndim == 3 and top.shape[2] == 3
    env.close()


def test_default_id_with_no_arguments_follows_the_design():
    env = gym.make(DEFAULT_ENV_ID)
    assert env.action_space == gym.spaces.Discrete(21)
    np.testing.assert_allclose(ACTIONS, np.linspace(-1.05, 1.05, 21))
    obs, info = env.reset(seed=0)
    assert obs["rgb"].shape == (84, 84, 3) and obs["rgb"].dtype == np.uint8
    assert obs["prev_reward"].shape == (1,) and obs["velocity"].shape == (2,)
    assert obs["prev_action"].shape == (21,) and obs["prev_action"].sum() == 0
    assert info["depth_label"].shape == (4, 16) and info["depth_label"].dtype.kind == "i"
    assert 0 <= info["position_label"] < 256
    assert info["path_m"] == 0.0 and info["collision"] is False
    obs, reward, terminated, truncated, info = env.step(10)
    assert obs["prev_action"][10] == 1 and obs["prev_action"].sum() == 1
    assert obs["prev_reward"][0] == pytest.approx(reward)
    assert obs["velocity"][0] == pytest.approx(0.2, abs=0.02), "drives forward at 0.2 m/s"
    assert info["path_m"] == pytest.approx(0.02, abs=0.003)
    env.close()


def _rollout(seed: int, steps: int = 60):
    env = MujocoNavEnv("corridor", image_size=48, random_start=True)
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames = [(obs["rgb"], env.last_depth, info["lidar"], info["pose"])]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(21)))
        frames.append((obs["rgb"], env.last_depth, info["lidar"], info["pose"], reward))
        if terminated or truncated:
            obs, info = env.reset()
    env.close()
    return frames


def test_same_seed_and_actions_give_identical_output():
    first, second = _rollout(3), _rollout(3)
    for a, b in zip(first, second, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    assert not np.array_equal(first[0][3], _rollout(4)[0][3]), "another seed, another random start"


def test_driving_straight_into_a_wall_ends_with_collision():
    env = MujocoNavEnv("corridor", image_size=32)
    # West corridor, facing north, 1.6 m before the north wall's face at y = 9.6.
    obs, info = env.reset(options={"pose": (1.0, 8.0, math.pi / 2)})
    steps, terminated = 0, False
    while not terminated and steps < 200:
        obs, reward, terminated, truncated, info = env.step(10)
        steps += 1
    assert terminated and not truncated and info["collision"] is True
    assert reward == -env.reward_config.collision_penalty
    assert info["pose"][1] + env.sim_config.robot_radius == pytest.approx(9.6, abs=0.02)
    assert steps == pytest.approx((9.6 - 0.15 - 8.0) / 0.02, abs=3)
    env.close()


def test_spins_in_place_turn_the_robot_on_the_spot_beside_a_wall():
    env = MujocoNavEnv("corridor", image_size=32, spin_in_place=True)
    assert env.action_space == gym.spaces.Discrete(23)
    start = (1.0, 9.6 - 0.15 - 0.05, math.pi / 2)  # facing the north wall, 5 cm off it: no turn rate clears it
    env.reset(options={"pose": start})
    for action, sign in ((21, -1), (22, 1)):  # right, then left
        before = env.reset(options={"pose": start})[1]["pose"]
        for _ in range(10):
            obs, reward, terminated, truncated, info = env.step(action)
            assert not terminated, "a spin in place touches nothing"
        assert math.dist(info["pose"][:2], before[:2]) < 0.01, "it stays where it is"
        turned = (info["pose"][2] - before[2] + math.pi) % (2 * math.pi) - math.pi
        assert turned == pytest.approx(sign * 1.05, abs=0.1), "a second at the fastest turn rate"
        assert obs["velocity"][0] == pytest.approx(0.0, abs=0.02) and obs["prev_action"][action] == 1
    env.close()


def test_step_limit_truncates():
    env = MujocoNavEnv("corridor", image_size=32, max_steps=5)
    env.reset(seed=0)
    results = [env.step(10) for _ in range(5)]
    assert [r[3] for r in results] == [False] * 4 + [True]
    assert not any(r[2] for r in results)
    env.close()


def _analytic_depth(
    height: int,
    width: int,
    fov_deg: float,
    cam_height: float,
    wall_distance: float,
    wall_height: float,
    max_depth: float,
) -> np.ndarray:
    """Z-depth of a pinhole camera facing a wall square-on, over a floor, sky above the wall."""
    tan_h = math.tan(math.radians(fov_deg) / 2)
    tan_v = tan_h * height / width
    v = 1 - (np.arange(height) + 0.5) / height * 2  # +1 top row … −1 bottom row
    up = v[:, None] * tan_v * np.ones((1, width))  # up-component of the ray per unit of forward
    depth = np.full((height, width), max_depth)
    floor = np.where(up < 0, cam_height / np.maximum(-up, 1e-9), np.inf)
    wall_hit = cam_height + up * wall_distance <= wall_height
    wall = np.where(wall_hit, wall_distance, np.inf)
    return np.minimum(depth, np.minimum(floor, wall))


@pytest.mark.parametrize("distance", [0.4, 0.9, 1.7, 3.0])
def test_depth_and_labels_agree_with_geometry_cell_by_cell(room_map: Path, distance: float):
    world = load_map(room_map)
    env = MujocoNavEnv(world, image_size=84)
    cfg = env.sim_config
    # The east wall's face is at x = 29 cells * 0.4 m = 11.6 m; the camera sits camera_forward ahead.
    x = 11.6 - distance - cfg.camera_forward
    obs, info = env.reset(options={"pose": (x, 6.0, 0.0)})
    truth = _analytic_depth(84, 84, cfg.fov_deg, cfg.camera_height, distance, world.wall_height, cfg.max_depth)
    rendered = env.last_depth
    close = np.abs(rendered - truth) <= 0.01 * truth + 0.005
    assert close.mean() > 0.97, "depth image matches the geometry except at a few edge pixels"

    true_cells = depth_cells(truth)
    ambiguous = np.min(np.abs(true_cells[..., None] - DEPTH_BIN_EDGES), axis=-1) < 0.03 * true_cells
    expected = depth_label(truth)
    label = info["depth_label"]
    assert np.array_equal(label[~ambiguous], expected[~ambiguous])
    assert np.all(np.abs(label - expected) <= 1)
    # The lidar ray at angle a meets the wall at distance / cos(a) from the robot centre.
    wall_from_centre = distance + cfg.camera_forward
    np.testing.assert_allclose(info["lidar"], wall_from_centre / np.cos(env.sim.lidar_angles), rtol=1e-6)
    env.close()


def test_each_of_the_64_cells_gets_its_own_label():
    centres = np.concatenate([[0.15], (DEPTH_BIN_EDGES[:-1] + DEPTH_BIN_EDGES[1:]) / 2, [6.0]])
    classes = (np.arange(64).reshape(4, 16) * 5) % 8  # a different pattern in every row
    image = np.kron(centres[classes], np.ones((21, 5)))  # 84 × 80 pixels, constant per cell
    np.testing.assert_array_equal(depth_label(image), classes)
    np.testing.assert_allclose(depth_cells(image), centres[classes])


def test_oblique_wall_gives_labels_that_vary_along_the_row():
    env = MujocoNavEnv("corridor", image_size=84)
    obs, info = env.reset(options={"pose": (1.0, 8.5, math.pi / 4)})
    assert len(np.unique(info["depth_label"][1])) >= 3
    env.close()


def test_position_labels_at_known_poses(room_map: Path):
    world = load_map("corridor")
    w, h = world.width, world.height
    assert position_label(0.01, h - 0.01, w, h) == 0
    assert position_label(w - 0.01, h - 0.01, w, h) == 15
    assert position_label(0.01, 0.01, w, h) == 240
    assert position_label(w - 0.01, 0.01, w, h) == 255
    assert position_label(w / 2 + 0.01, h / 2 - 0.01, w, h) == 8 * 16 + 8
    env = MujocoNavEnv("corridor", image_size=32)
    _, info = env.reset()  # start (1.0, 1.0): column 1, row 14 of the 16 × 16 grid
    assert info["position_label"] == 14 * 16 + 1
    _, info = env.reset(options={"pose": (9.0, 9.0, 0.0)})
    assert info["position_label"] == 1 * 16 + 14
    env.close()


def test_random_start_poses_are_clear_and_vary():
    env = MujocoNavEnv("corridor", image_size=32, random_start=True)
    world = env.world
    poses = []
    for seed in range(8):
        _, info = env.reset(seed=seed)
        x, y, _ = info["pose"]
        row, col = int(world.rows - y / world.cell_size), int(x / world.cell_size)
        assert world.is_free(row, col) and not info["collision"]
        assert info["lidar"].min() > env.sim_config.robot_radius
        poses.append((round(x, 3), round(y, 3)))
    assert len(set(poses)) >= 6
    env.close()


def test_bad_input_raises_clear_errors():
    env = MujocoNavEnv("corridor", image_size=32)
    env.reset(seed=0)
    for action in (21, -1, 2.5, "left"):
        with pytest.raises(ValueError, match="invalid action"):
            env.step(action)
    env.close()
    with pytest.raises(ValidationError, match="image_width"):
        MujocoNavEnv("corridor", image_size=(32, 4))
    with pytest.raises(ValidationError, match="fov_deg"):
        MujocoNavEnv("corridor", sim={"fov_deg": 200})
    with pytest.raises(ValidationError, match="control_period"):
        MujocoNavEnv("corridor", sim={"control_period": 0})
    with pytest.raises(MapError, match="unknown map"):
        gym.make(DEFAULT_ENV_ID, map="atlantis")
    with pytest.raises(ValueError, match="max_steps"):
        MujocoNavEnv("corridor", max_steps=0)
    with pytest.raises(RuntimeError, match="reset"):
        MujocoNavEnv("corridor", image_size=32).step(0)
