"""The transport between local processes (pipes): backpressure by rollout credits, an agent killed in the
middle of a message breaks only its own pipe, and messages are routed to whoever takes them."""

import multiprocessing
import os
import signal
import struct
import threading
import time

import numpy as np

from navga3c.bench.train_bench import synthetic_rollout
from navga3c.ga3c.inbox import Inbox
from navga3c.ga3c.link import EPISODE, REQUEST, ROLLOUT, EpisodeReport
from navga3c.ga3c.pipes import PipeAgentTransport, PipeServerTransport


def test_a_full_rollout_queue_holds_the_agent_back_until_stopped():
    link = PipeServerTransport(rollout_capacity=1)
    agent_link, stop = link.connect(0), threading.Event()
    rollout = synthetic_rollout(16, 3, np.random.default_rng(0))
    assert agent_link.send_rollout(rollout, stop)
    threading.Timer(0.5, stop.set).start()
    assert not agent_link.send_rollout(rollout, stop), "the queue is full: the agent waits, then stops"
    assert len(link.rollout(timeout=5)) == 3 and link.rollout(timeout=0.2) is None
    link.close()


def _die_in_the_middle_of_a_message(link: PipeAgentTransport, written) -> None:
    """An agent process that has written the start of a 1 MB message when it is killed."""
    os.write(link._outbox.fileno(), struct.pack("!i", 1 << 20) + b"x" * 4096)  # the pipe's own framing
    written.set()
    time.sleep(60)


def test_an_agent_killed_in_the_middle_of_a_message_leaves_the_others_talking():
    ctx = multiprocessing.get_context("spawn")
    link = PipeServerTransport(ctx)
    victim_link, written = link.connect(0), ctx.Event()
    victim = ctx.Process(target=_die_in_the_middle_of_a_message, args=(victim_link, written), daemon=True)
    victim.start()
    victim_link.handed_over()
    assert written.wait(30)
    os.kill(victim.pid, signal.SIGKILL)
    victim.join(timeout=10)
    other, stop = link.connect(1), threading.Event()
    for length in (3, 4, 5):
        assert other.send_rollout(synthetic_rollout(16, length, np.random.default_rng(length)), stop)
        other.report_episode(EpisodeReport(1, 1.0, length, 0.5, 0.4, 2, False))
    assert [len(link.rollout(timeout=10) or ()) for _ in range(3)] == [3, 4, 5]
    time.sleep(0.5)
    assert [r.steps for r in link.episodes()] == [3, 4, 5]
    link.close()


def test_the_inbox_routes_requests_in_batches_rollouts_with_their_credit_and_episode_reports():
    taken: list[int] = []

    class Counting(Inbox):
        def taken(self, key: int) -> None:
            taken.append(key)

    inbox = Counting()
    for key in range(5):
        inbox.route(REQUEST, (key, {}, ()))
    inbox.route(ROLLOUT, (3, "rollout of agent 3"))
    inbox.route(EPISODE, EpisodeReport(7, 1.0, 10, 2.0, 1.5, 4, False))
    assert [key for key, _, _ in inbox.requests(max_batch=3, timeout=1)] == [0, 1, 2]
    assert [key for key, _, _ in inbox.requests(max_batch=3, timeout=1)] == [3, 4]
    assert inbox.requests(max_batch=3, timeout=0.05) == []
    assert inbox.rollout(timeout=1) == "rollout of agent 3" and taken == [3], "its agent may send another"
    assert inbox.rollout(timeout=0.05) is None
    assert [r.robot for r in inbox.episodes()] == [7] and inbox.episodes() == []
