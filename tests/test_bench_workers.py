"""The benchmarks' worker processes: a worker that dies before its report is a clear error at once, and one
that does not exit after it is killed and named, so that no benchmark leaves a process behind."""

import multiprocessing
import time

import gymnasium as gym
import pytest

from navga3c.bench import env_bench
from navga3c.bench.env_bench import make_registered_env, parallel_step_times
from navga3c.envs import DEFAULT_ENV_ID


def _no_env() -> gym.Env:
    raise OSError("no simulator here")


def _slow_to_close_env() -> gym.Env:
    env = make_registered_env(DEFAULT_ENV_ID, 32)
    env.close = lambda: time.sleep(600)  # type: ignore[method-assign]
    return env


def test_a_worker_that_dies_before_reporting_is_a_clear_error_at_once():
    start = time.monotonic()
    with pytest.raises(RuntimeError, match=r"bench-worker-0 \(exit code 1\)"):
        parallel_step_times([_no_env], 0.5)
    assert time.monotonic() - start < 60, "not after the report's two-minute deadline"


def test_a_worker_that_does_not_exit_after_its_report_is_killed_and_named(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
):
    monkeypatch.setattr(env_bench, "JOIN_SECONDS", 2.0)
    run = parallel_step_times([_slow_to_close_env], 0.5)
    assert run.steps_per_s > 0 and run.times.size > 10, "its report still counts"
    err = capsys.readouterr().err
    assert "bench-worker-0" in err and "killed" in err, err
    assert multiprocessing.active_children() == [], "no worker left"
