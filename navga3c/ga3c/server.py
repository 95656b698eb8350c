"""The GA3C server: wires agents, predictors and trainers around the shared model, supervises them,
logs, checkpoints and stops cleanly (paper Fig. 2 and §II-C; GA3C's Server and ThreadDynamicAdjustment).

Faults: an agent process that dies (or whose loop fails) is reported, ended and replaced while training
goes on; SIGINT or SIGTERM stops every worker within seconds, writes a final checkpoint and leaves no
process behind; a NaN loss stops the run with :class:`TrainingError` before the weights change, so the
last checkpoint stays good. A run that trains no frame for ``stall_seconds`` (the watchdog), or whose
agent cannot be started (:meth:`AgentHandle.problem`), ends with a checkpoint and a :class:`TrainingError`
that says what it last saw.
"""

from __future__ import annotations

import copy
import random
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import torch

from navga3c.envs.fleets import BACKENDS
from navga3c.envs.pointnav import check_goal_range
from navga3c.ga3c.agent import AgentSpec
from navga3c.ga3c.checkpoint import load_weights
from navga3c.ga3c.config import TrainConfig, upper_bound
from navga3c.ga3c.launch import AgentHandle, AgentRuntime, make_transport
from navga3c.ga3c.run_folder import RunFolder, checkpoint_payload
from navga3c.ga3c.stats import RunLog, Stats
from navga3c.ga3c.workers import Predictor, SharedModel, Trainer, Worker
from navga3c.model.aux_tasks import tasks_of
from navga3c.sim.map_sources import MapSource

LOOP_SECONDS = 0.25
JOIN_SECONDS = 5.0
RESTART_WINDOW, MAX_RESTARTS_IN_WINDOW = 60.0, 10  # more agent deaths than this in a minute end the run
MAX_COUNTS = {name: upper_bound(name) for name in ("agents", "predictors", "trainers")}


class TrainingError(RuntimeError):
    """Training cannot go on (a NaN loss, a crashed predictor or trainer); the message says why."""


class Stalled(TrainingError):
    """Training stopped making progress (no frames for too long, an agent that cannot start); the weights are
    good, so the run ends with a checkpoint."""


def resolve_device(name: str) -> torch.device:
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"--device {name}: CUDA is not available on this machine; use --device cpu")
    return device


@dataclass
class Counts:
    agents: int
    predictors: int
    trainers: int


class CountAdjuster:
    """GA3C's dynamic adjustment: try ±1 on one count each period, keep it if frames/s went up."""

    def __init__(self, seed: int) -> None:
        self._rng = random.Random(seed)
        self._best_fps = 0.0
        self._before: Counts | None = None

    def next_counts(self, fps: float, counts: Counts) -> Counts:
        if self._before is not None and fps < self._best_fps:
            counts = self._before  # the last change did not help: undo it
        else:
            self._best_fps = fps
        self._before = counts
        kind = self._rng.choice(list(MAX_COUNTS))
        value = getattr(counts, kind) + self._rng.choice((-1, 1))
        changed = copy.copy(counts)
        setattr(changed, kind, min(max(value, 1), MAX_COUNTS[kind]))
        return changed


class Watchdog:
    """Notices a run that trains nothing: no new frame for ``seconds`` (None: never)."""

    def __init__(self, stats: Stats, seconds: float | None, now: float) -> None:
        self.stats, self.seconds = stats, seconds
        self._since, self._frames = now, stats.frames
        self._predictions, self._rollouts = stats.predictions, stats.rollouts

    def silence(self, now: float) -> str | None:
        """What was seen since the last trained frame, once that is ``seconds`` ago; else None."""
        stats = self.stats
        if stats.frames != self._frames:
            self._since, self._frames = now, stats.frames
            self._predictions, self._rollouts = stats.predictions, stats.rollouts
            return None
        if self.seconds is None or now - self._since < self.seconds:
            return None
        return (
            f"no frame trained for {now - self._since:.0f} s (stall_seconds {self.seconds:g}): "
            f"{stats.predictions - self._predictions} predictions and {stats.rollouts - self._rollouts} "
            f"rollouts taken by the trainers in that time, {stats.frames} frames trained in all"
        )


class GA3C:
    """One training run in ``run_dir``; ``resume`` continues from its latest checkpoint that loads.

    :param config: the run's settings
    :param run_dir: the run folder (config, checkpoints, logs, TensorBoard, final weights)
    :param resume: continue from the folder's newest checkpoint that loads (its config must match)
    :param agents: the transport and launcher the agents run on (:func:`~navga3c.ga3c.launch.make_transport`);
        default local processes over pipes
    """

    def __init__(
        self,
        config: TrainConfig,
        run_dir: Path,
        resume: bool = False,
        agents: AgentRuntime | None = None,
    ) -> None:
        self.config, self.run_dir = config, run_dir
        self.folder = RunFolder(run_dir)
        if not resume and (trained := self.folder.trained_in()):
            raise TrainingError(
                f"{run_dir} holds a run already ({', '.join(p.name for p in trained[:3])}): resume it "
                f"(navga3c train --resume {run_dir}) or train into another folder"
            )
        self.device = resolve_device(config.device)
        first = MapSource(config.map).first()  # a bad map (or map list) is one clear error here, before any agent
        if config.task == "pointnav":  # and so is a goal range it cannot hold
            check_goal_range(first, config.pointnav, config.sim.robot_radius)
        torch.set_num_threads(config.torch_threads)
        torch.manual_seed(config.seed)
        self.shared = SharedModel(config, self.device)
        self.checkpoints = self.folder.checkpoints(config.keep_checkpoints)
        self._next_key = 0
        counters: dict[str, Any] = {}
        self.skipped_checkpoints: list[str] = []  # damaged newer checkpoints passed over on resume
        self.dropped_episodes = 0  # episodes logged after the checkpoint resumed from
        if resume:
            path, payload, self.skipped_checkpoints = self.checkpoints.load_newest(self.device)
            load_weights(self.shared.net, payload, path)
            self.shared.optimizer.load_state_dict(payload["optimizer"])
            self.shared.version = payload["updates"]
            torch.set_rng_state(payload["torch_rng"])
            self._next_key = payload["next_agent_key"]
            counters = {k: payload[k] for k in ("frames", "updates", "episodes", "seconds")}
            self.dropped_episodes = self.folder.rewind_log(counters["frames"])
        self.stats = Stats(**counters)
        runtime = agents or make_transport("processes", config)
        self.link, self.launcher = runtime.transport, runtime.launcher
        self.tasks = tasks_of(config.aux)
        self.agents: list[AgentHandle] = []
        self.predictors: list[Worker] = []
        self.trainers: list[Worker] = []
        self._restart_times: list[float] = []
        self._workers_lock = threading.RLock()
        self._errors: list[tuple[str, BaseException]] = []
        self._stop_reason: str | None = None

    # -- workers -----------------------------------------------------------------------------------
    def _on_error(self, name: str, error: BaseException) -> None:
        self._errors.append((name, error))

    def _start_agent(self) -> AgentHandle:
        key = self._next_key
        self._next_key += 1
        seed = self.config.seed * 100_003 + key  # an agent's streams are spawned from it
        spec = AgentSpec(key, seed, self.config, self.tasks, BACKENDS.get(self.config.backend))
        return self.launcher.start(spec, self.link.connect(key))

    def _stop_agents(self, handles: list[AgentHandle]) -> None:
        for handle in handles:
            handle.request_stop()
        deadline = time.monotonic() + JOIN_SECONDS
        for handle in handles:
            handle.join(timeout=max(0.1, deadline - time.monotonic()))
            self.link.disconnect(handle.key)

    def _stop_threads(self, threads: list[Worker]) -> None:
        for thread in threads:
            thread.stop_event.set()
        for thread in threads:
            thread.join(timeout=JOIN_SECONDS)

    def set_counts(self, counts: Counts) -> None:
        """Start or stop agents, predictors and trainers to reach ``counts`` (from any thread)."""
        with self._workers_lock:
            while len(self.agents) < counts.agents:
                self.agents.append(self._start_agent())
            if len(self.agents) > counts.agents:
                self._stop_agents(self.agents[counts.agents :])
                del self.agents[counts.agents :]
            self._resize_threads(self.predictors, counts.predictors, self._new_predictor)
            self._resize_threads(self.trainers, counts.trainers, self._new_trainer)

    def _resize_threads(self, threads: list[Worker], count: int, make: Any) -> None:
        while len(threads) < count:
            thread = make(len(threads))
            thread.start()
            threads.append(thread)
        if len(threads) > count:
            self._stop_threads(threads[count:])
            del threads[count:]

    def _new_predictor(self, index: int) -> Worker:
        batch = self.config.max_predict_batch
        return Predictor(f"predictor-{index}", self.shared, self.link, batch, self.stats, self._on_error)

    def _new_trainer(self, index: int) -> Worker:
        return Trainer(f"trainer-{index}", self.shared, self.link, self.config, self.stats, self._on_error)

    @property
    def agent_restarts(self) -> int:
        return self.stats.agent_restarts

    @property
    def counts(self) -> Counts:
        return Counts(len(self.agents), len(self.predictors), len(self.trainers))

    def _replace_dead_agents(self, log: RunLog) -> None:
        with self._workers_lock:
            for i, handle in enumerate(self.agents):
                if not handle.alive() and not handle.stopping():
                    self._replace_agent(i, handle, log)

    def _replace_agent(self, i: int, handle: AgentHandle, log: RunLog) -> None:
        log.console.print(f"[red]{handle.describe()}; starting a replacement[/red]")
        handle.end()
        self.link.disconnect(handle.key)
        now = time.monotonic()
        self._restart_times = [t for t in self._restart_times if now - t < RESTART_WINDOW] + [now]
        if len(self._restart_times) > MAX_RESTARTS_IN_WINDOW:
            raise TrainingError(f"agents keep dying ({len(self._restart_times)} in a minute); see their errors above")
        self.agents[i] = self._start_agent()
        self.stats.agent_restarts += 1

    # -- checkpoints -------------------------------------------------------------------------------
    def save_checkpoint(self) -> Path:
        shared = self.shared
        with shared.lock:
            weights = {k: v.detach().clone() for k, v in shared.net.state_dict().items()}
            if not all(bool(torch.isfinite(v).all()) for v in weights.values()):
                raise TrainingError(f"weights are not finite at update {shared.version}: no checkpoint written")
            optimizer = copy.deepcopy(shared.optimizer.state_dict())
            updates = shared.version
        payload = checkpoint_payload(
            weights,
            optimizer,
            self.config.model_dump(),
            torch.get_rng_state(),
            updates=updates,
            frames=self.stats.frames,
            episodes=self.stats.episodes,
            seconds=self.stats.seconds,
            next_agent_key=self._next_key,
        )
        return self.checkpoints.save(payload, self.stats.frames)

    # -- the run -----------------------------------------------------------------------------------
    def request_stop(self, reason: str = "stopped on request") -> None:
        """Ask the run to stop at its next check (within a quarter of a second); safe from any thread."""
        self._stop_reason = reason

    def _handle_signal(self, signum: int, frame: FrameType | None) -> None:
        self.request_stop(f"stopped by {signal.Signals(signum).name}")

    def run(self) -> str:
        """Train until the frame budget, the time limit or a signal; return why it stopped."""
        config = self.config
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.folder.record_sitting(config.model_dump(), self.stats.frames, self.stats.seconds)
        config.save(self.folder.config)
        log = RunLog(self.folder, config.frames, self.stats, config.time_limit)
        for reason in self.skipped_checkpoints:
            log.console.print(f"[yellow]resume: skipped a checkpoint that does not load: {reason}[/yellow]")
        if self.dropped_episodes:
            log.console.print(
                f"[yellow]resume: dropped the {self.dropped_episodes} episodes logged after the checkpoint at "
                f"{self.stats.frames} frames from {self.folder.episodes.name}[/yellow]"
            )
        in_main_thread = threading.current_thread() is threading.main_thread()
        previous = (
            {s: signal.signal(s, self._handle_signal) for s in (signal.SIGINT, signal.SIGTERM)}
            if in_main_thread
            else {}
        )
        failed = True
        stalled: Stalled | None = None
        try:
            self.set_counts(Counts(config.agents, config.predictors, config.trainers))
            try:
                reason = self._supervise(log)
            except Stalled as error:
                stalled, reason = error, f"stopped: {error}"
            failed = False
        finally:
            self._stop_agents(self.agents)
            self._stop_threads(self.predictors + self.trainers)
            self.agents, self.predictors, self.trainers = [], [], []
            for report in self.link.episodes():
                log.episode(report)
            self.link.close()
            if not failed:
                path = self.save_checkpoint()
                log.console.print(f"{reason}; final checkpoint {path}")
            log.close()
            for s, handler in previous.items():
                signal.signal(s, handler)
        if stalled is not None:
            raise stalled
        return reason

    def _supervise(self, log: RunLog) -> str:
        """The run loop: log episodes, replace dead agents, log, checkpoint and adjust on time, until a stop
        condition; returns it. A failed worker raises :class:`TrainingError`."""
        config = self.config
        adjuster = CountAdjuster(config.seed) if config.dynamic else None
        started = time.monotonic()
        last_point = last_checkpoint = last_adjust = started
        adjust_frames = self.stats.frames
        watchdog = Watchdog(self.stats, config.stall_seconds, started)
        while True:
            time.sleep(LOOP_SECONDS)
            for report in self.link.episodes():
                log.episode(report)
            if self._errors:
                name, error = self._errors[0]
                raise TrainingError(f"{name} failed: {type(error).__name__}: {error}") from error
            now = time.monotonic()
            reason = self._stop_condition(now - started)
            if reason is not None:  # before replacing agents: a signal to the group may have ended them too
                return reason
            self._replace_dead_agents(log)
            self._check_progress(watchdog, now)
            if now - last_point >= config.log_every:
                rates = self.stats.rates()
                log.write_point(rates, self.stats.summary())
                log.update(rates, self.stats.summary())
                last_point = now
            if now - last_checkpoint >= config.checkpoint_every:
                self.save_checkpoint()
                last_checkpoint = now
            if adjuster is not None and now - last_adjust >= config.adjust_period:
                fps = (self.stats.frames - adjust_frames) / (now - last_adjust)
                self.set_counts(adjuster.next_counts(fps, self.counts))
                log.console.print(f"dynamic adjustment: {fps:.0f} fps, now {self.counts}")
                last_adjust, adjust_frames = now, self.stats.frames

    def _check_progress(self, watchdog: Watchdog, now: float) -> None:
        """Raise :class:`Stalled` when an agent cannot start or no frame was trained for too long."""
        with self._workers_lock:
            problems = [p for p in (handle.problem() for handle in self.agents) if p is not None]
            alive = sum(handle.alive() for handle in self.agents)
        if problems:
            raise Stalled("; ".join(problems))
        silence = watchdog.silence(now)
        if silence is not None:
            raise Stalled(f"{silence}; {alive} of {len(self.agents)} agents alive")

    def _stop_condition(self, elapsed: float) -> str | None:
        config = self.config
        if config.frames is not None and self.stats.frames >= config.frames:
            return f"frame budget of {config.frames} reached"
        if config.time_limit is not None and elapsed >= config.time_limit:
            return f"time limit of {config.time_limit:.0f} s reached"
        return self._stop_reason
