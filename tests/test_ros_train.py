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
        model="d2p",
        backend="ros",
        frames=300,
        image_size=32,
        agents=2,
        robots_per_agent=1,
        predictors=1,
        trainers=1,
        unroll=10,
    )
    ga3c = GA3C(config, tmp_path / "run")
    before = descendants(os.getpid())
    commands: dict[int, str] = {}
    most = {"rosmaster": 0, "navga3c.ros.sim_node": 0}  # the most running at once
    thread = threading.Thread(target=ga3c.run)
    thread.start()
    while thread.is_alive():
        running = descendants(os.getpid()) - before
        for pid in running:  # read again each time: between fork and exec a child shows its parent's command
            with contextlib.suppress(OSError):  # a process that ended in between
                command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
                commands[pid] = command or commands.get(pid, "")  # an ended process's cmdline is empty
        for name in most:
            most[name] = max(most[name], sum(name in commands.get(pid, "") for pid in alive(running)))
        time.sleep(0.3)
    thread.join()
    assert ga3c.stats.frames >= 300 and ga3c.stats.updates > 0
    # A master that finds its port taken exits and the launcher tries the next port, so count those at once.
    assert most == {"rosmaster": 2, "navga3c.ros.sim_node": 2}, "one master and one simulator node per agent"
    ours = {pid for pid, command in commands.items() if "multiprocessing.resource_tracker" not in command}
    assert not wait_gone(ours), f"left behind: {[commands[p] for p in alive(ours)]}"  # the tracker lives with us
