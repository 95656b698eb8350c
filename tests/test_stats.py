"""Run statistics: counters and trailing means, episodes.csv rows that read back, and the progress line."""

import csv
from dataclasses import replace
from pathlib import Path

import pytest

from navga3c.experiments.runs import compress_logs, read_episodes
from navga3c.ga3c.link import EpisodeReport
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.stats import EPISODE_FIELDS, RunLog, Stats


def report(robot: int, reward: float, collided: bool) -> EpisodeReport:
    return EpisodeReport(robot, reward, steps=100, path_m=2.0 * reward, max_displacement_m=1.0, coverage_cells=5,
                         collided=collided)  # fmt: skip


def test_summary_means_the_recent_episodes_and_updates():
    stats = Stats(frames=1000, episodes=3)
    stats.add_update(50, {"loss": 0.5}, lag=2.0)
    stats.add_update(50, {"loss": 0.25}, lag=4.0)
    for robot, reward, collided in [(0, 1.0, True), (3, 3.0, False)]:
        stats.add_episode(report(robot, reward, collided))
    summary = stats.summary()
    assert stats.frames == 1100 and stats.updates == 2 and stats.episodes == 5, "a resumed run counts on"
    assert summary["loss"] == 0.25, "the latest losses"
    assert summary["policy_lag"] == 3.0 and summary["episode_reward"] == 2.0 and summary["collision_rate"] == 0.5
    assert summary["episode_path_m"] == 4.0 and "agent_restarts" not in summary
    assert "shield_override_rate" not in summary, "no training shield, no override rate"
    stats.add_episode(replace(report(4, 2.0, False), steps=300, overrides=30))
    assert stats.summary()["shield_override_rate"] == 0.1, "the shielded episodes' share of steps overridden"


def test_episodes_csv_rows_read_back_and_the_progress_line_names_the_budget(tmp_path: Path):
    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir()
    stats = Stats()
    log = RunLog(folder, total_frames=10_000, stats=stats)
    stats.add_update(2_500, {"loss": 1.0}, lag=1.0)
    log.episode(report(5, 1.5, False))
    log.episode(report(6, 0.5, True))
    line = log.line({"fps": 500.0, "pps": 40.0, "tps": 10.0}, stats.summary())
    log.close()
    with folder.episodes.open() as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == EPISODE_FIELDS and [r["robot"] for r in rows] == ["5", "6"]
    episodes = read_episodes(folder.path)
    assert list(episodes.frames) == [2500, 2500] and list(episodes.reward) == pytest.approx([1.5, 0.5])
    assert line.startswith("25% ETA ") and "| 500 fps | 40 pred/s | 10.0 train/s |" in line, line
    assert "| lag 1.00 | reward 1.00 | path 2.00 |" in line and "| crash 0.50" in line, line
    by_clock = RunLog(RunFolder(tmp_path / "clock"), total_frames=None, stats=stats, time_limit=100.0)
    share, left = by_clock.budget()
    by_clock.close()
    assert share < 0.05 and 95 < left <= 100, "no frame budget: the time limit alone"


def test_a_kept_runs_packed_log_reads_back_and_resuming_unpacks_it(tmp_path: Path):
    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir()
    stats = Stats()
    log = RunLog(folder, total_frames=10_000, stats=stats)
    log.episode(report(5, 1.5, False))
    log.close()
    assert compress_logs(folder.path) == [folder.packed_episodes] and not folder.episodes.exists()
    assert list(read_episodes(folder.path).reward) == pytest.approx([1.5]), "read from the packed log"
    assert folder.rewind_log(stats.frames) == 0, "training on from the kept run drops none of its episodes"
    log = RunLog(folder, total_frames=10_000, stats=stats)
    log.episode(report(6, 0.5, True))
    log.close()
    assert not folder.packed_episodes.exists(), "unpacked, not left beside the plain log"
    assert list(read_episodes(folder.path).reward) == pytest.approx([1.5, 0.5]), "appended after the kept rows"
