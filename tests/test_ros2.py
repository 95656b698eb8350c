"""ROS 2 over real Cyclone DDS on the loopback: the simulator as a participant per ROS_DOMAIN_ID, driven by a
participant that is not the project's, the Gymnasium env over its topics equal to the embedded env step for
step, a killed simulator replaced, clear errors; no process left behind."""

import contextlib
import gc
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from parity import assert_same_episodes, rollout
from procs import alive, descendants, wait_for
from ros_support import no_ros_process_survives, started, wait_gone  # noqa: F401
from typer.testing import CliRunner

from navga3c.cli import app
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, save_atomically
from navga3c.ga3c.config import TrainConfig
from navga3c.lifetime import ChildProcess
from navga3c.model.network import NavGA3CNet
from navga3c.ros import RosError
from navga3c.ros.driving import TrainedPolicy
from navga3c.ros2 import DdsError
from navga3c.ros2.dds import domain_in_use
from navga3c.ros2.drive import Ros2Driver
from navga3c.ros2.env import Ros2NavEnv
from navga3c.ros2.fleet import ManagedRos2Env
from navga3c.ros2.launcher import Ros2Sim
from navga3c.sim.scene import SimConfig

SIZE = 32
PEER = Path(__file__).with_name("ros2_peer.py")
# The foreign participant's own configuration: loopback, no multicast, unicast discovery on 127.0.0.1.
PEER_CONFIG = """<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"
multicast="false"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto
</ParticipantIndex><Peers><Peer Address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"""


def sim_command(domain: int, log: Path) -> ChildProcess:
    argv = [sys.executable, "-m", "navga3c", "ros2-sim", "--domain", str(domain), "--image-size", str(SIZE)]
    return ChildProcess(f"ros2-sim on domain {domain}", argv, {}, log)


def test_a_foreign_participant_drives_the_simulator_and_another_domain_is_not_seen(tmp_path: Path):
    sims = [sim_command(domain, tmp_path / f"sim{domain}.log") for domain in (7, 8)]
    started([s.pid for s in sims])
    try:
        assert wait_for(lambda: domain_in_use(7) and domain_in_use(8), 30), [s.exit_report() for s in sims]
        config = tmp_path / "peer.xml"
        config.write_text(PEER_CONFIG)
        env = {**os.environ, "CYCLONEDDS_URI": f"file://{config}"}
        out = subprocess.run([sys.executable, str(PEER), "7", "20"], env=env, capture_output=True, text=True,
                             timeout=60, check=True).stdout  # fmt: skip
        seen = json.loads(out.strip().splitlines()[-1])
    finally:
        for s in sims:
            s.stop()
    assert seen["odom_publishers"] == 1, "one simulator on domain 7: the one on domain 8 is not seen"
    assert seen["cmd_subscribers"] == 1
    poses = np.array(seen["poses"])
    assert len(poses) == 20, "one odometry message answers each command (lock-step)"
    assert np.all(np.diff(poses[:, 2] * 1e9 + poses[:, 3]) > 0), "stamps advance"
    assert np.hypot(*(poses[-1, :2] - poses[0, :2])) > 0.1, "the odometry moved"
    assert seen["scans"] and min(seen["scans"]) == max(seen["scans"]) > 0, "every scan has all its rays"


def test_ros2_env_equals_embedded_env_step_for_step():
    steps = 150
    env = ManagedRos2Env("corridor", domain=21, image_size=SIZE, random_start=True, max_steps=40)
    pids = started(env.ros2.pids())
    try:
        over_dds = rollout(env, 3, steps)
    finally:
        env.close()
    embedded_env = MujocoNavEnv("corridor", image_size=SIZE, random_start=True, max_steps=40)
    embedded = rollout(embedded_env, 3, steps)
    embedded_env.close()
    ends = [f["ended"] for f in embedded[1:]]
    assert any(t for t, _ in ends) and any(t for _, t in ends), "the rollout covers collisions and truncations"
    assert_same_episodes(over_dds, embedded)
    assert not wait_gone(pids), "the simulator stopped with the env"


def test_the_simulator_serves_the_next_env_after_one_goes_away(tmp_path: Path):
    """An env that goes away leaves a sample without data on each topic it wrote; the simulator skips those
    and answers the next env as it answered the first."""
    sim = sim_command(23, tmp_path / "sim.log")
    started([sim.pid])
    rounds = []
    try:
        assert wait_for(lambda: domain_in_use(23), 30), sim.exit_report()
        for _ in range(2):
            env = Ros2NavEnv("corridor", domain=23, image_size=SIZE)
            env.reset(options={"pose": (1.0, 2.0, math.pi / 2)})
            rounds.append([env.step(10)[4]["pose"] for _ in range(3)])
            env.close()
            del env
            gc.collect()  # the participant goes with the env
            time.sleep(0.5)
            assert sim.alive(), sim.exit_report()
    finally:
        sim.stop()
    np.testing.assert_array_equal(rounds[0], rounds[1])


def test_a_killed_simulator_is_reported_and_replaced():
    env = ManagedRos2Env("corridor", domain=22, image_size=SIZE)
    start_pose = {"pose": (1.0, 2.0, math.pi / 2)}
    try:
        first = started(env.ros2.pids())
        env.reset(options=start_pose)
        for _ in range(5):
            assert not env.step(10)[3]
        os.kill(first[0], signal.SIGKILL)
        assert wait_for(lambda: not alive(set(first)), 5)
        clock = time.monotonic()
        _, reward, terminated, truncated, info = env.step(10)
        noticed = time.monotonic() - clock
        with pytest.raises(RuntimeError, match="call reset"):
            env.step(10)
        env.reset(options=start_pose)
        second = started(env.ros2.pids())
        after = [env.step(10) for _ in range(5)]
    finally:
        env.close()
    assert (terminated, truncated, reward) == (False, True, 0.0), "the broken episode ends as truncated"
    assert "ROS 2 simulator (pid" in info["ros_error"] and "exited with code -9" in info["ros_error"]
    assert noticed < 0.5, "noticed at the next step, not at a timeout"
    assert env.restarts == 1 and set(first).isdisjoint(second)
    embedded = MujocoNavEnv("corridor", image_size=SIZE)
    embedded.reset(options=start_pose)
    for _, reward, terminated, truncated, step_info in after:
        _, expected, *ends, expected_info = embedded.step(10)
        assert (reward, terminated, truncated) == (pytest.approx(expected, abs=1e-6), *ends)
        np.testing.assert_allclose(step_info["pose"], expected_info["pose"], atol=1e-12)
    embedded.close()


@pytest.mark.alone
def test_no_simulator_a_busy_domain_and_a_bad_domain_are_clear_errors():
    start = time.monotonic()
    with pytest.raises(DdsError, match=r"after 1 s on ROS_DOMAIN_ID 23: no publisher of rt/camera/image_raw"):
        Ros2NavEnv(domain=23, timeout=1.0)
    assert time.monotonic() - start < 3.0
    with Ros2Sim(24, sim=None) as sim:
        started(sim.pids())
        with pytest.raises(DdsError, match="ROS_DOMAIN_ID 24 is already in use"):
            Ros2Sim(24)
    with pytest.raises(DdsError, match="between 0 and 232, got 300"):
        Ros2Sim(300)


def test_camera_of_another_size_is_a_clear_error():
    with Ros2Sim(25) as sim:  # renders 84×84
        started(sim.pids())
        env = Ros2NavEnv("corridor", domain=25, image_size=SIZE)
        try:
            with pytest.raises(RosError, match=r"/camera/image_raw: a 84×84 image; the environment expects 32×32"):
                env.reset()
        finally:
            env.close()


def ros2_simulators(pid: int) -> dict[int, int]:
    """The ROS 2 simulator processes below ``pid``: domain → pid."""
    found = {}
    for child in alive(descendants(pid)):
        with contextlib.suppress(OSError, ValueError):
            argv = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
            if b"navga3c.ros2.sim_node" in argv:
                found[json.loads(argv[argv.index(b"navga3c.ros2.sim_node") + 1])["domain"]] = child
    return found


def robots_with_episodes(run: Path) -> set[str]:
    path = run / "episodes.csv"
    return {line.split(",")[3] for line in path.read_text().splitlines()[1:]} if path.is_file() else set()


def test_training_over_ros2_replaces_a_killed_simulator_and_ctrl_c_leaves_nothing(tmp_path: Path):
    run = tmp_path / "run"
    argv = [sys.executable, "-m", "navga3c", "train", "--backend", "ros2", "--model", "d2", "--agents", "2",
            "--robots", "1", "--image-size", str(SIZE), "--frames", "10000000", "--run-dir", str(run)]  # fmt: skip
    log = (tmp_path / "train.log").open("wb")
    train = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert wait_for(lambda: robots_with_episodes(run) == {"0", "1"}, 120), "both robots train over DDS"
        first = ros2_simulators(train.pid)
        assert sorted(first) == [100, 101], "one simulator per agent, each on its own domain"
        every = set(started(list(first.values()))) | descendants(train.pid)
        os.kill(first[100], signal.SIGKILL)
        assert wait_for(lambda: ros2_simulators(train.pid).get(100, first[100]) != first[100], 60), "replaced"
        every |= descendants(train.pid)
        episodes = len((run / "episodes.csv").read_text().splitlines())
        assert wait_for(lambda: len((run / "episodes.csv").read_text().splitlines()) > episodes + 2, 90), "and on"
        every |= descendants(train.pid)
        os.killpg(train.pid, signal.SIGINT)  # Ctrl-C in a terminal: SIGINT to the foreground process group
        assert train.wait(60) is not None
    finally:
        if train.poll() is None:
            os.killpg(train.pid, signal.SIGKILL)
            train.wait()
        log.close()
    text = (tmp_path / "train.log").read_text()
    assert "restarting the simulator on ROS_DOMAIN_ID 100" in text and "Traceback" not in text
    assert not wait_gone(every), f"left behind after Ctrl-C: {sorted(alive(every))}"


def test_drive_node_drives_a_policy_over_ros2_until_a_wall():
    turns = 15  # a quarter turn left: facing the corridor's west wall from the start, then straight into it
    with Ros2Sim(26, sim=SimConfig(image_width=SIZE, image_height=SIZE)) as sim:
        started(sim.pids())
        driver = Ros2Driver(26, sim=sim.sim)
        try:
            policy = TrainedPolicy(lambda obs, n: (20 if n < turns else 10, n + 1), 0, sim=sim.sim)
            run = driver.drive(policy, steps=200)
        finally:
            driver.close()
    assert run.collided and turns < run.steps < 60 and run.state == run.steps
    assert run.actions[:turns] == [20] * turns and set(run.actions[turns:]) == {10}
    assert run.rewards[-1] == -2.0 and min(run.rewards[:-1]) > -0.1, "the lidar-based reward, the wall's penalty last"
    assert run.distance == pytest.approx(0.02 * run.steps, rel=0.1)


def test_ros2_drive_runs_a_checkpoint_and_names_a_missing_one(tmp_path: Path):
    run = tmp_path / "run"
    run.mkdir()
    config = TrainConfig(model="d2p", image_size=SIZE)
    config.save(run / "config.yaml")
    save_atomically({"model": NavGA3CNet(SIZE, SIZE, aux=config.aux).state_dict()}, run / FINAL_WEIGHTS)
    with Ros2Sim(27, sim=config.sim) as sim:
        started(sim.pids())
        result = CliRunner().invoke(app, ["ros2-drive", str(run), "--domain", "27", "--steps", "20"])
    assert result.exit_code == 0, result.output
    assert re.match(r"drove (20 steps|\d+ steps, .*stopped at a wall)", result.output), result.output
    missing = CliRunner().invoke(app, ["ros2-drive", str(tmp_path / "nowhere"), "--domain", "27"])
    assert missing.exit_code == 1 and "no such run folder" in missing.output


def test_dds_is_configured_for_the_loopback_only(tmp_path: Path):
    """What Cyclone itself reports for the project's configuration (its trace, in a fresh process): only the
    loopback interface selected, multicast off on it, 127.0.0.1 the one discovery peer."""
    trace = tmp_path / "trace.log"
    code = (
        "from cyclonedds.domain import Domain, DomainParticipant\n"
        "from navga3c.ros2.dds import LOOPBACK_CONFIG\n"
        f"tracing = '<Tracing><Category>config</Category><OutputFile>{trace}</OutputFile></Tracing></Domain>'\n"
        "domain = Domain(56, LOOPBACK_CONFIG.replace('</Domain>', tracing))\n"
        "DomainParticipant(56)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=30)
    text = trace.read_text()
    selected = re.search(r"selected interfaces: (.*?) \(", text)
    assert selected and selected.group(1) == "lo", text[-2000:]
    assert "disabling multicast on interface lo" in text and "AllowMulticast/#text: false" in text
    assert re.findall(r"Peer\[@Address\]: (\S+)", text) == ["127.0.0.1"]
