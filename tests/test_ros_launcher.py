"""The multi-master launcher for real: independent masters, busy ports, dying simulators, killed parents."""

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from procs import alive
from ros_support import in_process, no_ros_process_survives, require_ros, started, wait_gone  # noqa: F401

require_ros()

from navga3c.envs.mujoco_env import MujocoNavEnv  # noqa: E402
from navga3c.ros import RosError  # noqa: E402
from navga3c.ros.env import RosNavEnv  # noqa: E402
from navga3c.ros.fleet import ManagedRosEnv  # noqa: E402
from navga3c.ros.launcher import RosSim  # noqa: E402
from navga3c.ros.master import MasterClient  # noqa: E402
from navga3c.ros.processes import start_master  # noqa: E402

SIZE = 32


def poses(env, seed: int, steps: int) -> np.ndarray:
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(int(rng.integers(21)))
        out.append(info["pose"])
        if terminated or truncated:
            env.reset()
    return np.array(out)


def drive_on_own_master(seed: int, steps: int) -> tuple[int, list[int], np.ndarray]:
    # All three race for the port; three simulators starting at once on two busy cores may take over 10 s.
    env = ManagedRosEnv("corridor", image_size=SIZE, random_start=True, base_port=11451, timeout=30)
    try:
        return env.ros.port, env.ros.pids(), poses(env, seed, steps)
    finally:
        env.close()


def test_three_masters_at_once_are_independent():
    from concurrent.futures import ThreadPoolExecutor

    steps = 60
    with ThreadPoolExecutor(3) as pool:  # its futures carry a child's failure (multiprocessing's pool would hang)
        results = list(pool.map(lambda seed: in_process(drive_on_own_master, seed, steps), (0, 1, 2)))
    for _, pids, _ in results:
        started(pids)
    ports = [port for port, _, _ in results]
    assert len(set(ports)) == 3, f"three masters on three ports, got {ports}"
    for seed, (_, _, ros_poses) in zip((0, 1, 2), results, strict=True):
        embedded = MujocoNavEnv("corridor", image_size=SIZE, random_start=True)
        expected = poses(embedded, seed, steps)
        embedded.close()
        np.testing.assert_allclose(ros_poses, expected, atol=1e-12, err_msg=f"agent {seed} saw another's robot")
    assert len({tuple(p[-1]) for _, _, p in results}) == 3


def test_busy_ports_are_skipped(tmp_path: Path):
    base = 11461
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", base))  # something that is not a master
    blocker.listen()
    port, foreign = start_master([base + 1], tmp_path / "foreign")  # a master that is not ours
    started([foreign.pid])
    try:
        with RosSim("corridor", base_port=base, root=tmp_path / "ours", timeout=20) as sim:
            started(sim.pids())
            assert sim.port == base + 2
            assert MasterClient(sim.uri).pid() == sim.master.pid
            assert MasterClient(f"http://localhost:{base + 1}").pid() == foreign.pid, "the other master is untouched"
            sim.check()
    finally:
        foreign.stop()
        blocker.close()


def kill_mid_episode(victim: str) -> dict:
    """Kill the master or the simulator node during an episode of a managed env; what the agent sees."""
    env = ManagedRosEnv("corridor", image_size=SIZE, base_port=11471)
    start_pose = {"pose": (1.0, 2.0, math.pi / 2)}
    try:
        first, port = env.ros.pids(), env.ros.port
        env.reset(options=start_pose)
        for _ in range(5):
            assert not env.step(10)[3]
        process = getattr(env.ros, victim)
        os.kill(process.pid, signal.SIGKILL)
        while process.alive():
            time.sleep(0.001)
        clock = time.monotonic()
        _, reward, terminated, truncated, info = env.step(10)
        noticed = time.monotonic() - clock
        with pytest.raises(RuntimeError, match="call reset"):
            env.step(10)
        env.reset(options=start_pose)
        after = [env.step(10) for _ in range(5)]
        return {
            "first": first, "second": env.ros.pids(), "port": port, "port_after": env.ros.port,
            "noticed": noticed, "reward": reward, "ended": (terminated, truncated), "error": info.get("ros_error"),
            "failures": env.failures, "after": [(step[1], step[2], step[3], step[4]["pose"]) for step in after],
        }  # fmt: skip
    finally:
        env.close()


@pytest.mark.parametrize("victim", ["node", "master"])
def test_a_killed_simulator_or_master_is_reported_and_replaced(victim: str):
    result = in_process(kill_mid_episode, victim)
    started(result["first"] + result["second"])
    name = {"node": "simulator node", "master": "ROS master"}[victim]
    assert result["ended"] == (False, True) and result["reward"] == 0.0, "the broken episode ends as truncated"
    assert f"the {name} (pid" in result["error"] and "exited with code -9" in result["error"]
    assert result["noticed"] < 0.5, "noticed at the next step, not at a timeout"
    assert len(result["failures"]) == 1, f"one restart, not one per failure of: {result['failures']}"
    assert result["port_after"] == result["port"]
    assert not set(result["first"]) & set(result["second"]), "a fresh master and a fresh simulator"
    # the new simulator drives as the embedded one does from the same pose
    embedded = MujocoNavEnv("corridor", image_size=SIZE)
    embedded.reset(options={"pose": (1.0, 2.0, math.pi / 2)})
    for reward, terminated, truncated, pose in result["after"]:
        _, expected_reward, *ends, info = embedded.step(10)
        assert (reward, terminated, truncated) == (pytest.approx(expected_reward, abs=1e-6), *ends)
        np.testing.assert_allclose(pose, info["pose"], atol=1e-12)
    embedded.close()


def dead_simulator_under_a_bare_env() -> dict:
    """A RosNavEnv on a RosSim: the watchdog reports a killed node at once; without one, the timeout does."""
    with RosSim("corridor", sim=None, base_port=11481) as sim:
        env = RosNavEnv("corridor", master_uri=sim.uri, timeout=5.0, watchdog=sim.check)
        result = {"pids": sim.pids()}
        try:
            for case in ("watchdog", "timeout"):
                env.reset()
                os.kill(sim.node.pid, signal.SIGKILL)
                clock = time.monotonic()
                with pytest.raises(RosError) as err:
                    env.step(10)
                result[case] = str(err.value), time.monotonic() - clock
                sim.restart()  # a fresh master on the same port and a fresh node: the env registers again
                env.connect()
                result["pids"] += sim.pids()
                env.watchdog, env.timeout = None, 1.0
            return result
        finally:
            env.close()


def test_a_dead_simulator_is_a_clear_error():
    result = in_process(dead_simulator_under_a_bare_env)
    started(result["pids"])
    message, waited = result["watchdog"]
    assert waited < 1.0 and "the simulator node (pid" in message and "exited with code -9" in message
    message, waited = result["timeout"]
    assert 0.9 < waited < 2.0
    assert "timed out after 1 s" in message and "http://localhost:" in message and "/camera/rgb/image_raw" in message


def test_nothing_survives_a_killed_parent(tmp_path: Path):
    code = (
        "import sys, time; import navga3c; from navga3c.ros.launcher import RosSim\n"
        "sim = RosSim('corridor', base_port=11491, root=__import__('pathlib').Path(sys.argv[1]))\n"
        "print(*sim.pids(), flush=True); time.sleep(120)"
    )
    parent = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        pids = started([int(pid) for pid in parent.stdout.readline().split()])
        assert len(pids) == 2 and alive(set(pids)) == set(pids)
    finally:
        parent.kill()
        parent.wait()
    assert not wait_gone(pids, 5.0), "master and simulator died with their SIGKILLed parent"
