"""Domain randomization: seeded, switchable kind by kind, and visible to the camera."""

import numpy as np

from navga3c.envs.fleets import RobotFleet
from navga3c.envs.mujoco_env import MujocoNavEnv


def test_domain_randomization_is_seeded_switchable_and_changes_what_the_camera_sees():
    def views(randomize: dict, seeds: range) -> list:
        env = MujocoNavEnv("corridor", image_size=32, sim={"randomize": randomize})
        out = [(env.reset(seed=s)[0]["rgb"], env.sim.model.cam_fovy.copy()) for s in seeds]
        env.close()
        return out

    nominal = views({"enabled": False}, range(3))
    randomized = views({"enabled": True}, range(3))
    assert all(np.array_equal(nominal[0][0], rgb) for rgb, _ in nominal), "off: the same view every episode"
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(randomized, views({"enabled": True}, range(3)), strict=True))
    assert len({tuple(fovy) for _, fovy in randomized}) == 3, "the field of view changes with the seed"
    assert all(np.abs(rgb.astype(int) - nominal[0][0]).mean() > 2 for rgb, _ in randomized)
    all_but_noise_off = {"enabled": True, "wall_colour": 0, "floor_tint": 0, "light": 0,
                         "camera_height": 0, "camera_pitch_deg": 0, "fov_deg": 0}  # fmt: skip
    quiet = views(all_but_noise_off | {"image_noise": 0}, range(2))
    assert all(np.array_equal(rgb, nominal[0][0]) for rgb, _ in quiet), "every kind can be switched off"
    noise_only = views(all_but_noise_off | {"image_noise": 3}, range(1))
    difference = noise_only[0][0].astype(float) - nominal[0][0]
    assert abs(difference.mean()) < 0.2 and 2.8 < difference.std() < 3.2, "unbiased noise of the stated s.d."
    fleet = RobotFleet(2, "corridor", image_size=32, sim={"randomize": {"enabled": True}})
    assert fleet.envs[0].sim.model is not fleet.envs[1].sim.model, "each robot randomizes a model of its own"
    fleet.close()
