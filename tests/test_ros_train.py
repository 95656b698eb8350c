"""``navga3c train --backend ros``: GA3C with every agent on its own ROS master and simulator node."""

import contextlib
import os
import threading
import time
from pathlib import Path

from procs import alive, descendants
from ros_support import no_ros_process_survives, require_ros, wait_gone  # noqa: F401

require_ros()

from navga3c.ga3c.config import TrainConfig  # noqa: E402
from navga3c.ga3c.server import GA3C  # noqa: E402


def test_training_over_ros_multimaster_trains_and_leaves_no_process(tmp_path: Path):
    config = TrainConfig(
        model="d2p", backend="ros", frames=300, image_size=32, agents=2, predictors=1, trainers=1, unroll=10
    )
    ga3c = GA3C(config, tmp_path / "run")
    before = descendants(os.getpid())
    commands: dict[int, str] = {}
    thread = threading.Thread(target=ga3c.run)
    thread.start()
    while thread.is_alive():
        for pid in descendants(os.getpid()) - before - set(commands):
            with contextlib.suppress(OSError):  # a process that ended in between
                commands[pid] = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        time.sleep(0.3)
    thread.join()
    assert ga3c.stats.frames >= 300 and ga3c.stats.updates > 0
    assert sum("rosmaster" in c for c in commands.values()) == 2, "one master per agent"
    assert sum("navga3c.ros.sim_node" in c for c in commands.values()) == 2, "one simulator node per master"
    assert not wait_gone(set(commands)), f"left behind: {[commands[p] for p in alive(set(commands))]}"
