"""``navga3c eval --bag``: each evaluation episode a rosbag2 bag (MCAP) that a library the project did not write
(rosbags) opens and decodes, message by message, with what the episode did."""

import json
from pathlib import Path

import numpy as np
import torch
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from navga3c.cli import app
from navga3c.envs.tasks import ACTIONS, FORWARD_SPEED
from navga3c.evaluation.trajectories import read_trajectories, trajectories_path
from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, save_atomically
from navga3c.ga3c.config import TrainConfig
from navga3c.model.network import NavGA3CNet

TOPICS = {
    "/camera/image_raw": "sensor_msgs/msg/Image", "/camera/depth/image_raw": "sensor_msgs/msg/Image",
    "/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry", "/tf": "tf2_msgs/msg/TFMessage",
    "/clock": "rosgraph_msgs/msg/Clock", "/bumper": "sensor_msgs/msg/Range", "/cmd_vel": "geometry_msgs/msg/Twist",
    "/navga3c/d2/prediction": "sensor_msgs/msg/Image", "/navga3c/p/prediction": "sensor_msgs/msg/Image",
}  # fmt: skip


PREDICTIONS = {"/navga3c/d2/prediction", "/navga3c/p/prediction"}


def decode(bag: Path, topics: dict[str, str] = TOPICS) -> dict[str, list]:
    """Every message of every topic of a bag, decoded by rosbags: topic → [(ns, message)]."""
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == topics
        for connection, ns, raw in reader.messages():
            out.setdefault(connection.topic, []).append((ns, reader.deserialize(raw, connection.msgtype)))
    return out


def test_eval_writes_each_episode_as_a_bag_rosbags_decodes(tmp_path: Path):
    config = TrainConfig(model="d2p", image_size=32, max_steps=30)
    run = tmp_path / "run"
    run.mkdir()
    config.save(run / "config.yaml")
    torch.manual_seed(0)
    save_atomically({"model": NavGA3CNet(32, 32, aux=config.aux).state_dict()}, run / FINAL_WEIGHTS)
    bags = tmp_path / "bags"
    result = CliRunner().invoke(app, ["eval", str(run), "--episodes", "2", "--random-start", "--bag", str(bags)])
    assert result.exit_code == 0, result.output
    assert "rosbag2 bags: 2" in result.output
    episodes = json.loads((run / "eval.json").read_text())["per_episode"]
    trajectories = read_trajectories(trajectories_path(run / "eval.json"))
    for index, episode in enumerate(episodes):
        bag = bags / f"episode-{index:03d}"
        assert (bag / "metadata.yaml").is_file() and list(bag.glob("*.mcap"))
        topics = decode(bag)
        steps = episode["steps"]
        assert len(topics["/odom"]) == steps + 1, "the reset's set, then one per step"
        assert len(topics["/cmd_vel"]) == len(topics["/navga3c/d2/prediction"]) == steps
        for topic in TOPICS.keys() - {"/cmd_vel", "/navga3c/d2/prediction", "/navga3c/p/prediction"}:
            assert len(topics[topic]) == steps + 1, topic
        odom = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for _, m in topics["/odom"]])
        np.testing.assert_allclose(odom, np.array(trajectories[index])[:, :2], atol=1e-9)
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in topics["/odom"]]
        assert stamps == [ns for ns, _ in topics["/odom"]] == sorted(set(stamps)), "one set per control period"
        ns, image = topics["/camera/image_raw"][-1]
        assert (image.width, image.height, image.encoding, len(image.data)) == (32, 32, "rgb8", 32 * 32 * 3)
        depth = topics["/camera/depth/image_raw"][-1][1]
        assert depth.encoding == "32FC1" and np.frombuffer(depth.data.tobytes(), "<f4").max() > 0
        position = topics["/navga3c/p/prediction"][-1][1]
        assert (position.width, position.height, position.encoding) == (16, 16, "mono8")
        assert np.frombuffer(position.data.tobytes(), np.uint8).max() == 255, "the likeliest cell brightest"
        commands = {(round(m.linear.x, 9), round(m.angular.z, 9)) for _, m in topics["/cmd_vel"]}
        assert commands <= {(FORWARD_SPEED, round(float(rate), 9)) for rate in ACTIONS}, "the actions' commands"
        assert topics["/bumper"][-1][1].range == (-np.inf if episode["collided"] else np.inf)
    again = CliRunner().invoke(app, ["eval", str(run), "--episodes", "1", "--bag", str(bags)])
    assert again.exit_code == 2 and "not empty" in again.output


def test_a_baselines_episodes_are_bags_too(tmp_path: Path):
    argv = ["eval", "--baseline", "wall-follower", "--episodes", "1", "--max-steps", "25",
            "--out", str(tmp_path / "out"), "--bag", str(tmp_path / "bags")]  # fmt: skip
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    steps = json.loads((tmp_path / "out" / "eval.json").read_text())["per_episode"][0]["steps"]
    topics = decode(tmp_path / "bags" / "episode-000", {k: v for k, v in TOPICS.items() if k not in PREDICTIONS})
    assert len(topics["/odom"]) == steps + 1 and len(topics["/cmd_vel"]) == steps
