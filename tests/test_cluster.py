"""Training and sweeps on a real multi-node Ray cluster on this machine: a head node without CPUs (so that
everything placed runs on the workers) and two worker nodes, on loopback."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from procs import alive, descendants, own_descendants, wait_for

ray = pytest.importorskip("ray", reason="Ray is installed by scripts/setup.sh")
from ray.cluster_utils import Cluster  # noqa: E402

from navga3c.cluster.connect import (  # noqa: E402
    JOIN_SECONDS,
    LOOPBACK,
    SYSTEM_CONFIG,
    ClusterError,
    connect,
    is_loopback,
    pin_node_address_to_loopback,
)
from navga3c.cluster.sweep import cluster_executor  # noqa: E402
from navga3c.experiments.runs import trained_frames  # noqa: E402
from navga3c.experiments.table1 import run_folder, train_all  # noqa: E402
from navga3c.ga3c.config import TrainConfig  # noqa: E402
from navga3c.ga3c.launch import make_transport  # noqa: E402
from navga3c.ga3c.server import GA3C  # noqa: E402

pytestmark = pytest.mark.alone  # Ray's start-up and joins, and the replacements and errors promised within seconds

NODE = {"num_cpus": 2, "object_store_memory": 80 * 2**20, "node_ip_address": LOOPBACK}
SMALL = {"image_size": 32, "agents": 2, "robots_per_agent": 2, "log_every": 1.0, "unroll": 10}


@pytest.fixture(scope="module")
def cluster():
    before = own_descendants()
    head = {**NODE, "num_cpus": 0, "include_dashboard": False, "_system_config": SYSTEM_CONFIG}
    cluster = Cluster(initialize_head=True, head_node_args=head)
    for _ in range(2):
        cluster.add_node(**NODE)
    pin_node_address_to_loopback()
    ray.init(address=cluster.address)
    yield cluster
    ray.shutdown()
    cluster.shutdown()
    assert wait_for(lambda: not alive(own_descendants() - before), 30), "no Ray process is left"


def test_agents_train_on_worker_nodes_and_a_lost_node_is_replaced(cluster, tmp_path: Path):
    workers = {node.node_id: node for node in cluster.worker_nodes}
    config = TrainConfig(model="d2", frames=10**9, time_limit=120, **SMALL)
    agents = make_transport("ray", config)
    ga3c = GA3C(config, tmp_path / "run", agents=agents)
    thread = threading.Thread(target=ga3c.run)
    thread.start()
    try:
        assert wait_for(lambda: ga3c.stats.updates >= 2, 90), "training started"
        nodes = [agent.where()[0] for agent in ga3c.agents]
        assert set(nodes) <= set(workers), "agents sit on the worker nodes"
        lost = workers[nodes[0]]
        cluster.remove_node(lost)
        assert wait_for(lambda: ga3c.agent_restarts >= 1, 30), "the lost agent is seen and replaced"
        frames = ga3c.stats.frames
        assert wait_for(lambda: ga3c.stats.frames > frames + 200, 30), "training goes on within 30 s"
        placed = [agent.where() for agent in ga3c.agents]
        assert all(node != lost.node_id for node, _ in placed)
        assert ga3c.stats.summary()["agent_restarts"] == ga3c.agent_restarts, "shown on the progress line"
    finally:
        ga3c.request_stop()
        thread.join(timeout=60)
        cluster.add_node(**NODE)  # back to two workers for the other tests
    assert not thread.is_alive()
    assert (tmp_path / "run" / "checkpoints").is_dir() and (tmp_path / "run" / "episodes.csv").is_file()
    assert wait_for(lambda: not alive({pid for _, pid in placed}), 30), "every agent actor ended with the run"


def test_an_agent_whose_loop_fails_is_ended_and_its_replacement_takes_its_cpus(cluster, tmp_path: Path):
    """Two agents of 2 CPUs fill the two workers: the replacement can only start once the old actor is gone."""
    config = TrainConfig(model="none", frames=10**9, time_limit=150, **SMALL)
    agents = make_transport("ray", config, agent_cpus=2)
    ga3c = GA3C(config, tmp_path / "run", agents=agents)
    thread = threading.Thread(target=ga3c.run)
    thread.start()
    try:
        assert wait_for(lambda: ga3c.stats.updates >= 2, 90), "training started"
        failing = ga3c.agents[0]
        _, old_pid = failing.where()
        # The agent loop's next reply is not a prediction: the loop raises inside its actor.
        failing.actor.__ray_call__.remote(lambda actor: actor._end._replies.put("not a prediction"))
        assert wait_for(lambda: ga3c.agent_restarts >= 1, 30), "the failure is seen and the agent replaced"
        assert wait_for(lambda: not alive({old_pid}), 30), "the failed actor's process is ended"
        frames = ga3c.stats.frames
        assert wait_for(lambda: ga3c.stats.frames > frames + 200, 60), "frames keep rising"
        assert all(agent.where()[1] != old_pid for agent in ga3c.agents), "the replacement runs on the freed CPUs"
    finally:
        ga3c.request_stop()
        thread.join(timeout=60)
    assert not thread.is_alive()


def test_an_agent_that_no_node_can_take_ends_the_run_naming_what_it_waited_for(cluster, tmp_path: Path, monkeypatch):
    from navga3c.cluster import agents
    from navga3c.ga3c.server import Stalled

    monkeypatch.setattr(agents, "PLACEMENT_SECONDS", 3.0)
    config = TrainConfig(model="none", frames=10**9, **{**SMALL, "agents": 1})
    agents = make_transport("ray", config, agent_cpus=8)  # no node has 8 CPUs
    with pytest.raises(
        Stalled, match=r"waited 3 s for a node with \{'CPU': 8.0\} free; the cluster has \{'CPU': 4.0\} free"
    ):
        GA3C(config, tmp_path / "run", agents=agents).run()


def test_a_sweep_of_four_runs_over_two_nodes_finishes_with_all_results(cluster, tmp_path: Path):
    root = tmp_path / "table1"
    overrides = {**SMALL, "max_steps": 40}
    presets = ("none", "d2")
    executor = cluster_executor(cpus_per_run=2)  # one run per node at a time
    began = time.monotonic()
    assert train_all(root, 2, 300, 1, overrides, presets, executor=executor) == 4
    for preset in presets:
        for seed in range(2):
            folder = run_folder(root, preset, seed)
            assert trained_frames(folder) >= 300
            assert json.loads((folder / "eval.json").read_text())["episodes"] == 1
            assert (folder / "eval-random-start.json").is_file() and (folder / "model.pt").is_file()
    assert (root / "baselines" / "wall-follower" / "eval.json").is_file()
    stamps = [p.stat().st_mtime_ns for p in sorted(root.rglob("eval.json"))]
    assert train_all(root, 2, 300, 1, overrides, presets, executor=executor) == 0, "finished runs are skipped"
    assert [p.stat().st_mtime_ns for p in sorted(root.rglob("eval.json"))] == stamps
    print(f"sweep of 4 runs: {time.monotonic() - began:.0f} s")


def test_a_driver_killed_outright_leaves_no_actor_behind(cluster, tmp_path: Path):
    """A separate driver starts a run on the cluster and is SIGKILLed: its actors end with its job."""
    script = f"""
import os, sys, threading
import ray
from pathlib import Path
from navga3c.cluster.agents import ray_agents
from navga3c.ga3c.config import TrainConfig
from navga3c.cluster.connect import pin_node_address_to_loopback
from navga3c.ga3c.server import GA3C
pin_node_address_to_loopback()
ray.init(address={cluster.address!r})
config = TrainConfig(model="none", frames=10**9, **{SMALL!r})
agents = ray_agents(config)
ga3c = GA3C(config, Path({str(tmp_path / "run")!r}), agents=agents)
threading.Thread(target=ga3c.run, daemon=True).start()
while ga3c.stats.updates < 1:
    threading.Event().wait(0.2)
print(*(a.where()[1] for a in ga3c.agents), flush=True)
threading.Event().wait()
"""
    driver = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        pids = {int(p) for p in driver.stdout.readline().split()}
        assert len(pids) == 2 and alive(pids)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait(timeout=10)
    assert wait_for(lambda: not alive(pids), 60), "the killed driver's agent actors are gone"


def test_an_address_where_no_cluster_answers_is_one_clear_error():
    with pytest.raises(ClusterError, match="127.0.0.1:9: no Ray head node answers"):
        connect("127.0.0.1:9")
    with pytest.raises(ClusterError, match="HOST:PORT"):
        connect("headnode")
    result = subprocess.run(
        [sys.executable, "-m", "navga3c", "train", "--ray", "127.0.0.1:9", "--frames", "10"],
        capture_output=True, text=True, env={**os.environ, "NO_COLOR": "1"}, timeout=60,
    )  # fmt: skip
    assert result.returncode == 1 and "no Ray head node answers" in result.stderr


def test_a_port_that_is_no_ray_head_is_one_clear_error_once_the_join_gives_up():
    """Within ``JOIN_SECONDS`` of the driver's start (docs/cluster.md: 30 s in all on an idle machine); the
    start itself, Python and the imports, is timed here, as a loaded machine can take 10 s for it."""
    import socket

    began = time.monotonic()
    subprocess.run([sys.executable, "-c", "import navga3c.ga3c.server, ray"], check=True, timeout=90)
    startup = time.monotonic() - began
    with socket.socket() as server:
        server.bind((LOOPBACK, 0))
        server.listen(8)
        address = f"{LOOPBACK}:{server.getsockname()[1]}"
        began = time.monotonic()
        result = subprocess.run(
            [sys.executable, "-m", "navga3c", "train", "--ray", address, "--frames", "10"],
            capture_output=True, text=True, env={**os.environ, "NO_COLOR": "1"}, timeout=90,
        )  # fmt: skip
    assert time.monotonic() - began < startup + JOIN_SECONDS + 5, "it gave up joining on time"
    assert (
        result.returncode == 1
        and f"error: --ray {address}: the server there did not let this driver join" in result.stderr
    )


def _train_command(tmp_path: Path, address: str) -> list[str]:
    return [sys.executable, "-m", "navga3c", "train", "--ray", address, "--frames", "300", "--agents", "1",
            "--robots", "2", "--image-size", "32", "--model", "none", "--run-dir", str(tmp_path / "run")]  # fmt: skip


def test_a_head_on_loopback_is_joined_by_its_loopback_address(cluster, tmp_path: Path):
    """Ray would rewrite 127.0.0.1 into the network address, where this head does not listen."""
    assert cluster.address.startswith(f"{LOOPBACK}:")
    result = subprocess.run(_train_command(tmp_path, cluster.address), capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and "frame budget of 300 reached" in result.stdout + result.stderr


def test_ray_local_starts_its_own_cluster_beside_another_and_listens_on_loopback_only(cluster, tmp_path: Path):
    import psutil

    driver = subprocess.Popen(
        _train_command(tmp_path, "local"), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    listening: set[str] = set()
    try:
        while driver.poll() is None:
            ours = descendants(driver.pid) | {driver.pid}
            for conn in psutil.net_connections(kind="inet"):
                if conn.status == psutil.CONN_LISTEN and conn.pid in ours:
                    listening.add(conn.laddr.ip)
            time.sleep(0.5)
        output = driver.stdout.read()
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 0 and "frame budget of 300 reached" in output, output[-2000:]
    assert listening and all(is_loopback(ip) for ip in listening), f"listening on {listening}"


def test_an_agent_end_flushes_on_a_request_or_a_credit_wait_and_pickles_without_its_queues():
    import pickle

    from navga3c.bench.train_bench import synthetic_rollout
    from navga3c.cluster.transport import RayAgentTransport
    from navga3c.ga3c.agent import zero_state
    from navga3c.ga3c.link import REQUEST, ROLLOUT

    end = pickle.loads(pickle.dumps(RayAgentTransport(7, capacity=1)))  # as an actor receives it
    stop = threading.Event()
    rollout = synthetic_rollout(8, 3, np.random.default_rng(0))
    assert end.send_rollout(rollout, stop)
    began = time.monotonic()
    assert [kind for kind, _ in end.take(0.3)] == [ROLLOUT] and time.monotonic() - began >= 0.25, "waits for more"
    sender = threading.Thread(target=lambda: end.send_rollout(rollout, stop))  # no credit left: it waits
    sender.start()
    began = time.monotonic()
    assert end.take(5.0) == [] and time.monotonic() - began < 2 and sender.is_alive(), "a credit wait flushes"
    end.give(None, credits=1)
    sender.join(timeout=5)
    assert [kind for kind, _ in end.take(0.3)] == [ROLLOUT]
    replies = []
    asker = threading.Thread(target=lambda: replies.append(end.predict({}, zero_state(1), stop)))
    asker.start()
    [(kind, (key, _, _))] = end.take(5.0)
    assert kind == REQUEST and key == 7
    end.give("the prediction", credits=0)
    asker.join(timeout=5)
    assert replies == ["the prediction"]
