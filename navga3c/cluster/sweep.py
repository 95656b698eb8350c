"""Sweeps on a Ray cluster: the independent runs of an experiment (``navga3c experiment table1 --ray``) in
parallel, each a Ray task that reserves its CPUs on one node and trains and evaluates there as on one
machine (agent processes, predictor and trainer threads).

No shared file system is needed: a task gets its run folder (what an earlier sitting left, to resume from)
as an archive and hands the finished folder back the same way, and the driver unpacks it into the
experiment's folder as each run ends. A task whose node dies is run again elsewhere by Ray (from the
folder the driver holds); Ctrl-C cancels the tasks still running, and the finished runs stay.
"""

from __future__ import annotations

import io
import tarfile
import tempfile
from dataclasses import replace
from pathlib import Path

import ray

from navga3c.experiments.sweep import PlannedRun, RunExecutor, train_run

NODE_FAILURE_RETRIES = 3


def pack(folder: Path) -> bytes:
    """The folder's files as an uncompressed tar archive (checkpoints do not compress)."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as archive:
        if folder.is_dir():
            for path in sorted(folder.rglob("*")):
                archive.add(path, arcname=str(path.relative_to(folder)), recursive=False)
    return buffer.getvalue()


def unpack(data: bytes, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as archive:
        archive.extractall(folder, filter="data")


def _train_and_evaluate(run: PlannedRun, archive: bytes) -> tuple[bool, bytes]:
    """A Ray task: the run, trained and evaluated in a folder of its node's own; whether it finished, and the
    folder."""
    with tempfile.TemporaryDirectory(prefix="navga3c-run-") as scratch:
        here = Path(scratch) / run.folder.name
        unpack(archive, here)
        run = replace(run, folder=here)
        finished = train_run(run)
        if finished:
            run.evaluation(here, run.config.seed)
        return finished, pack(here)


def cluster_executor(cpus_per_run: float | None = None) -> RunExecutor:
    """An executor that runs an experiment's runs as parallel Ray tasks on the connected cluster, each
    reserving ``cpus_per_run`` CPUs (default: one per agent process and one for the predictor and trainer)."""
    train_remotely = ray.remote(max_retries=NODE_FAILURE_RETRIES)(_train_and_evaluate)

    def execute(planned: list[PlannedRun]) -> int:
        tasks = {}
        for run in planned:
            cpus = cpus_per_run if cpus_per_run is not None else run.config.agents + 1
            placed = train_remotely.options(num_cpus=cpus, name=f"navga3c-{run.folder.name}")
            tasks[placed.remote(run, pack(run.folder))] = run
            print(f"{run.name}: queued on the cluster ({cpus:g} CPUs)")
        finished = 0
        try:
            while tasks:
                [ready], _ = ray.wait(list(tasks), num_returns=1)
                run = tasks.pop(ready)
                complete, archive = ray.get(ready)
                unpack(archive, run.folder)
                finished += complete
                print(f"{run.name}: {'finished' if complete else 'stopped early'} on the cluster → {run.folder}")
        finally:
            for task in tasks:
                ray.cancel(task, force=True)
        return finished

    return execute
