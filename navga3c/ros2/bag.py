"""Evaluation episodes as rosbag2 bags (MCAP storage), for Foxglove, ``ros2 bag play`` or any rosbag2 reader.

:class:`EpisodeBags` is an :class:`~navga3c.evaluation.episodes.EpisodeRecorder`: episode ``i`` of an
evaluation becomes the bag folder ``DIR/episode-iii`` (``metadata.yaml`` and one ``.mcap`` file), written
with the ``rosbags`` library. Time is simulated time from 0, one control period per step. Each step has one
set, as the ROS 2 simulator publishes it (:mod:`navga3c.ros2.interface`): ``/camera/image_raw``,
``/camera/depth/image_raw``, ``/scan``, ``/odom``, ``/tf``, ``/clock``; the ``/cmd_vel`` that led to it,
stamped at the step before; and what each auxiliary head predicted at the step before, as ``mono8``
pictures on ``/navga3c/<task>/prediction`` (depth heads: 4 × 16 cells, darker nearer; position heads: the
16 × 16 grid, brightest likeliest). The first set (the reset) has no command, so ``/odom`` has one message
more than the episode has steps. Messages are the CDR the DDS side writes (:mod:`navga3c.ros2.messages`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.writer import Connection
from rosbags.typesys import Stores, get_typestore

from navga3c.ros.fields import DEPTH_FRAME, RGB_FRAME
from navga3c.ros2 import messages as m
from navga3c.ros2.interface import Ros2Topics, bumper_msg, image_msg, odom_msg, scan_msg, tf_msg, time_msg, twist_msg

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
PREDICTION_FRAME = "navga3c_prediction"


def _type_name(msg: Any) -> str:
    """``sensor_msgs::msg::dds_::Image_`` → ``sensor_msgs/msg/Image``."""
    package, _, _, name = type(msg).__idl_typename__.split("::")
    return f"{package}/msg/{name.rstrip('_')}"


class EpisodeBags:
    """Writes each evaluation episode as a rosbag2 bag in ``folder`` (see the module docstring)."""

    def __init__(self, folder: Path, topics: Ros2Topics | None = None) -> None:
        self.folder, self.topics = folder, topics or Ros2Topics()
        self.folder.mkdir(parents=True, exist_ok=True)
        self._open: dict[int, tuple[Writer, dict[str, Connection], list[int]]] = {}  # episode → writer, topics, [ns]
        self.written: list[Path] = []

    def path(self, episode: int) -> Path:
        return self.folder / f"episode-{episode:03d}"

    def begin(self, episode: int, env: Any, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        path = self.path(episode)
        if path.exists():
            raise FileExistsError(f"{path} exists: give --bag a new or empty folder")
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        self._open[episode] = writer, {}, [0]
        self._write_set(episode, env, obs, info)

    def step(
        self,
        episode: int,
        env: Any,
        action: int,
        obs: dict[str, np.ndarray],
        info: dict[str, Any],
        predictions: dict[str, np.ndarray],
    ) -> None:
        clock = self._open[episode][2]
        before = clock[0]
        self._write(episode, self.topics.cmd_vel, twist_msg(*env.unwrapped.task.velocities(action)), before)
        for task, picture in predictions.items():
            self._write(episode, f"/navga3c/{task}/prediction", image_msg(picture, before, PREDICTION_FRAME), before)
        clock[0] = before + round(env.unwrapped.sim_config.control_period * 1e9)
        self._write_set(episode, env, obs, info)

    def end(self, episode: int) -> None:
        writer, _, _ = self._open.pop(episode)
        writer.close()
        self.written.append(self.path(episode))

    def close(self) -> None:
        """Close the bags of episodes that did not end (an evaluation that failed): they stay readable."""
        for episode in list(self._open):
            self.end(episode)

    def _write_set(self, episode: int, env: Any, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        ns, t, base = self._open[episode][2][0], self.topics, env.unwrapped
        cfg = base.sim_config
        pose, velocity = np.asarray(info["pose"]), obs["velocity"]
        self._write(episode, t.clock, m.Clock(clock=time_msg(ns)), ns)
        self._write(episode, t.tf, tf_msg(pose, ns), ns)
        self._write(episode, t.rgb, image_msg(obs["rgb"], ns, RGB_FRAME), ns)
        self._write(episode, t.depth, image_msg(base.last_depth.astype(np.float32), ns, DEPTH_FRAME), ns)
        ranges = np.asarray(info["lidar"], dtype=np.float64)
        self._write(
            episode, t.scan, scan_msg(ranges, math.radians(cfg.fov_deg), cfg.lidar_range, cfg.control_period, ns), ns
        )
        if t.bumper:
            self._write(episode, t.bumper, bumper_msg(bool(info["collision"]), ns), ns)
        self._write(episode, t.odom, odom_msg(pose, velocity, ns), ns)

    def _write(self, episode: int, topic: str, msg: Any, ns: int) -> None:
        writer, connections, _ = self._open[episode]
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, _type_name(msg), typestore=TYPESTORE)
        writer.write(connections[topic], ns, msg.serialize())
