"""What a person watches during training: counters, rates, losses, policy lag, episode results.

:class:`Stats` is filled by the worker threads; :class:`RunLog` turns it into a live progress line (rich),
TensorBoard scalars and one CSV row per episode, all in the run folder.
"""

from __future__ import annotations

import csv
import threading
import time
from collections import deque
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from torch.utils.tensorboard import SummaryWriter

from navga3c.envs.metrics import EPISODE_METRICS
from navga3c.ga3c.link import EpisodeReport
from navga3c.ga3c.run_folder import RunFolder
from navga3c.model.aux_tasks import AUX_TASKS

EPISODE_WINDOW = 20
EPISODE_FIELDS = ("episode", "frames", "seconds", "robot", "reward", *EPISODE_METRICS, "success", "spl")  # the last
# two PointNav's (empty for the wander task)


class Stats:
    """Thread-safe counters and recent values; ``frames`` counts frames trained on."""

    def __init__(self, frames: int = 0, updates: int = 0, episodes: int = 0, seconds: float = 0.0) -> None:
        self._lock = threading.Lock()
        self.frames, self.updates, self.episodes, self.predictions = frames, updates, episodes, 0
        self.rollouts = 0  # rollouts the trainers took, this sitting
        self.agent_restarts = 0  # agents (or their nodes) that died and were replaced, this sitting
        self.seconds_before = seconds  # wall-clock time of earlier sittings of a resumed run
        self.started = time.monotonic()
        self.losses: dict[str, float] = {}
        self.lags: deque[float] = deque(maxlen=50)
        self.recent: deque[EpisodeReport] = deque(maxlen=EPISODE_WINDOW)
        self._last_rates = (self.started, self.frames, self.predictions, self.updates)

    @property
    def seconds(self) -> float:
        return self.seconds_before + time.monotonic() - self.started

    def add_predictions(self, count: int) -> None:
        with self._lock:
            self.predictions += count

    def add_rollout(self) -> None:
        with self._lock:
            self.rollouts += 1

    def add_update(self, frames: int, losses: dict[str, float], lag: float) -> None:
        with self._lock:
            self.frames += frames
            self.updates += 1
            self.losses = losses
            self.lags.append(lag)

    def add_episode(self, report: EpisodeReport) -> int:
        with self._lock:
            self.episodes += 1
            self.recent.append(report)
            return self.episodes

    def rates(self) -> dict[str, float]:
        """Frames, predictions and updates per second since the previous call."""
        with self._lock:
            now = time.monotonic()
            then, frames, predictions, updates = self._last_rates
            self._last_rates = (now, self.frames, self.predictions, self.updates)
            dt = max(now - then, 1e-9)
            return {
                "fps": (self.frames - frames) / dt,
                "pps": (self.predictions - predictions) / dt,
                "tps": (self.updates - updates) / dt,
            }

    def summary(self) -> dict[str, float]:
        """Means over the recent episodes and updates, and the latest losses."""
        with self._lock:
            out: dict[str, float] = dict(self.losses)
            if self.agent_restarts:
                out["agent_restarts"] = self.agent_restarts
            if self.lags:
                out["policy_lag"] = sum(self.lags) / len(self.lags)
            if self.recent:
                n = len(self.recent)
                out["episode_reward"] = sum(e.reward for e in self.recent) / n
                out["episode_path_m"] = sum(e.path_m for e in self.recent) / n
                out["episode_max_displacement_m"] = sum(e.max_displacement_m for e in self.recent) / n
                out["episode_coverage_cells"] = sum(e.coverage_cells for e in self.recent) / n
                out["episode_steps"] = sum(e.steps for e in self.recent) / n
                out["collision_rate"] = sum(e.collided for e in self.recent) / n
                shielded = [e for e in self.recent if e.overrides is not None]
                if shielded:
                    overrides = sum(e.overrides or 0 for e in shielded)
                    out["shield_override_rate"] = overrides / sum(e.steps for e in shielded)
                goals = [e for e in self.recent if e.spl is not None]
                if goals:
                    out["goal_success_rate"] = sum(bool(e.success) for e in goals) / len(goals)
                    out["goal_spl"] = sum(e.spl or 0.0 for e in goals) / len(goals)
            return out


class RunLog:
    """Progress line, TensorBoard and ``episodes.csv`` of one run folder."""

    def __init__(
        self, folder: RunFolder, total_frames: int | None, stats: Stats, time_limit: float | None = None
    ) -> None:
        self.stats, self.total_frames, self.time_limit = stats, total_frames, time_limit
        self._started, self._start_frames = time.monotonic(), stats.frames
        self.writer = SummaryWriter(str(folder.tensorboard))
        path = folder.episodes
        new = not path.exists()
        self._csv_file = path.open("a", newline="")
        self._csv = csv.writer(self._csv_file)
        if new:
            self._csv.writerow(EPISODE_FIELDS)
        self.console = Console(stderr=True)
        self._progress = Progress(
            TextColumn("[bold]frames"),
            BarColumn(bar_width=24),
            MofNCompleteColumn(),
            TaskProgressColumn(),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[line]}"),
            console=self.console,
            refresh_per_second=2,
            disable=not self.console.is_terminal,
        )
        self._task = self._progress.add_task("train", total=total_frames, completed=stats.frames, line="")
        self._progress.start()
        self._last_line = ""

    def episode(self, report: EpisodeReport) -> None:
        number = self.stats.add_episode(report)
        row: list[Any] = [number, self.stats.frames, round(self.stats.seconds, 2), report.robot]
        row += [round(report.reward, 4), round(report.path_m, 4), round(report.max_displacement_m, 4)]
        row += [report.coverage_cells, int(report.collided), report.steps]
        row += ["" if report.success is None else int(report.success)]
        row += ["" if report.spl is None else round(report.spl, 4)]
        self._csv.writerow(row)

    def budget(self) -> tuple[float, float]:
        """The share of the budget done and the seconds still to go, by the frame budget (None: none) at this
        sitting's mean rate or by the time limit, whichever ends sooner."""
        elapsed = time.monotonic() - self._started
        done = self.stats.frames - self._start_frames
        share, left = 0.0, float("inf")
        if self.total_frames is not None:
            share = self.stats.frames / self.total_frames
            left = (self.total_frames - self.stats.frames) * elapsed / done if done > 0 else left
        if self.time_limit is not None:
            share = max(share, elapsed / self.time_limit)
            left = min(left, self.time_limit - elapsed)
        return min(share, 1.0), max(left, 0.0)

    def line(self, rates: dict[str, float], summary: dict[str, float]) -> str:
        share, left = self.budget()
        eta = "?" if left == float("inf") else time.strftime("%H:%M:%S", time.gmtime(left))
        parts = [f"{share:.0%} ETA {eta}", f"{rates['fps']:.0f} fps", f"{rates['pps']:.0f} pred/s"]
        parts.append(f"{rates['tps']:.1f} train/s")
        for key, label in (
            ("agent_restarts", "restarts"),
            ("policy_lag", "lag"),
            ("episode_reward", "reward"),
            ("episode_path_m", "path"),
            ("episode_max_displacement_m", "disp"),
            ("episode_coverage_cells", "cells"),
            ("collision_rate", "crash"),
            ("shield_override_rate", "shield"),
            ("goal_success_rate", "success"),
            ("goal_spl", "SPL"),
            ("policy_loss", "π"),
            ("value_loss", "V"),
            ("entropy", "H"),
            *((f"{task.name}_loss", task.title) for task in AUX_TASKS.values()),
        ):
            if key == "agent_restarts" and key in summary:
                parts.append(f"{label} {summary[key]:.0f}")
            elif key in summary:
                parts.append(f"{label} {summary[key]:.2f}")
        return " | ".join(parts)

    def update(self, rates: dict[str, float], summary: dict[str, float]) -> None:
        self._last_line = self.line(rates, summary)
        self._progress.update(self._task, completed=self.stats.frames, line=self._last_line)

    def write_point(self, rates: dict[str, float], summary: dict[str, float]) -> None:
        """A TensorBoard point of everything, and a plain log line when there is no live progress bar."""
        step = self.stats.frames
        for key, value in {**rates, **summary}.items():
            self.writer.add_scalar(key, value, step)
        self.writer.flush()
        self._csv_file.flush()
        if not self.console.is_terminal:
            self.console.print(f"frames {step} | {self.line(rates, summary)}", highlight=False, soft_wrap=True)

    def close(self) -> None:
        self._progress.stop()
        self.writer.close()
        self._csv_file.close()
