"""A transport registered with one call: a run's agents as threads of the server's own process, talking
through queues (the Protocols of navga3c.ga3c.link and navga3c.ga3c.launch), trained through GA3C."""

import queue
import threading
from pathlib import Path

import pytest
from procs import own_descendants

from navga3c.ga3c.agent import AgentSpec, agent_loop
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.inbox import Inbox
from navga3c.ga3c.launch import TRANSPORTS, AgentRuntime, make_transport, register_transport
from navga3c.ga3c.link import (
    EPISODE,
    REQUEST,
    ROLLOUT,
    EpisodeReport,
    Observation,
    Prediction,
    Rollout,
    State,
    StopEvent,
    wait_credit,
    wait_reply,
)
from navga3c.ga3c.server import GA3C


class QueueAgentTransport:
    def __init__(self, key: int, inbox: Inbox, credits: threading.BoundedSemaphore | None) -> None:
        self.key, self.inbox, self.credits = key, inbox, credits
        self.replies: queue.Queue[Prediction] = queue.Queue()

    def predict(self, obs: Observation, state: State, stop: StopEvent) -> Prediction | None:
        self.inbox.route(REQUEST, (self.key, obs, state))
        return wait_reply(self.replies, stop)

    def send_rollout(self, rollout: Rollout, stop: StopEvent) -> bool:
        if not wait_credit(self.credits, stop):
            return False
        self.inbox.route(ROLLOUT, (self.key, rollout))
        return True

    def report_episode(self, report: EpisodeReport) -> None:
        self.inbox.route(EPISODE, report)

    def close(self) -> None:
        pass


class QueueServerTransport(Inbox):
    def __init__(self, capacity: int) -> None:
        super().__init__()
        self.capacity, self.ends = capacity, {}

    def connect(self, key: int) -> QueueAgentTransport:
        credits = threading.BoundedSemaphore(self.capacity) if self.capacity else None
        self.ends[key] = QueueAgentTransport(key, self, credits)
        return self.ends[key]

    def disconnect(self, key: int) -> None:
        self.ends.pop(key, None)

    def reply(self, key: int, prediction: Prediction) -> None:
        if key in self.ends:
            self.ends[key].replies.put(prediction)

    def taken(self, key: int) -> None:
        end = self.ends.get(key)
        if end is not None and end.credits is not None:
            end.credits.release()

    def close(self) -> None:
        self.ends.clear()


class ThreadHandle:
    def __init__(self, key: int, thread: threading.Thread, stop: threading.Event) -> None:
        self.key, self.thread, self._stop = key, thread, stop

    def alive(self) -> bool:
        return self.thread.is_alive()

    def stopping(self) -> bool:
        return self._stop.is_set()

    def request_stop(self) -> None:
        self._stop.set()

    def join(self, timeout: float) -> bool:
        self.thread.join(timeout)
        return not self.thread.is_alive()

    def end(self) -> None:
        self._stop.set()
        self.join(timeout=5.0)

    def problem(self) -> str | None:
        return None

    def describe(self) -> str:
        return f"agent {self.key} ({self.thread.name}) ended"


class ThreadLauncher:
    def __init__(self) -> None:
        self.started: list[ThreadHandle] = []

    def start(self, spec: AgentSpec, link: QueueAgentTransport) -> ThreadHandle:
        stop = threading.Event()
        thread = threading.Thread(target=agent_loop, args=(spec, link, stop), name=f"agent-{spec.key}", daemon=True)
        thread.start()
        self.started.append(ThreadHandle(spec.key, thread, stop))
        return self.started[-1]


def threads(config: TrainConfig) -> AgentRuntime:
    return AgentRuntime(QueueServerTransport(config.rollout_credits), ThreadLauncher())


@pytest.fixture
def thread_transport() -> None:
    register_transport("threads", threads)  # the one call
    yield
    TRANSPORTS.unregister("threads")


def test_a_transport_registered_with_one_call_trains_with_agents_as_threads(thread_transport: None, tmp_path: Path):
    config = TrainConfig(model="d2", frames=400, agents=2, robots_per_agent=2, image_size=32, unroll=10,
                         max_steps=40)  # fmt: skip
    before = own_descendants()
    agents = make_transport("threads", config)
    assert "frame budget" in GA3C(config, tmp_path / "run", agents=agents).run()
    assert (tmp_path / "run" / "episodes.csv").read_text().count("\n") > 1, "episodes reported"
    names = [handle.thread.name for handle in agents.launcher.started]
    assert names == ["agent-0", "agent-1"] and own_descendants() <= before, "threads, no process started"
    assert not any(t.name.startswith("agent-") for t in threading.enumerate()), "every agent thread ended"
    with pytest.raises(ValueError, match="unknown agent transport 'pigeons': choose one of processes, ray"):
        make_transport("pigeons", config)
