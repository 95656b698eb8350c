"""``navga3c bench``: benchmarks that print a table and write JSON with ``--json``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from navga3c.commands.common import JsonOption, fail, parse_sets
from navga3c.ros import DEFAULT_BASE_PORT
from navga3c.ros2 import DEFAULT_BASE_DOMAIN

bench_app = typer.Typer(help="Benchmarks: print a table and write JSON with --json.", no_args_is_help=True)


@bench_app.command("env")
def bench_env(
    env_id: Annotated[str, typer.Option(help="Gymnasium id")] = "navga3c/Corridor-v0",
    steps: Annotated[int, typer.Option(help="steps timed one by one in one process")] = 2000,
    seconds: Annotated[float, typer.Option(help="duration of the one-process-per-core run")] = 10.0,
    processes: Annotated[int | None, typer.Option(help="processes of the parallel run (default: cores)")] = None,
    json_path: JsonOption = None,
) -> None:
    """Environment steps/s at 64×64 and 84×84: one process, and one process per core."""
    from navga3c.bench.env_bench import main

    main(json_path, env_id=env_id, steps=steps, seconds=seconds, processes=processes)


@bench_app.command("train")
def bench_train(
    model: Annotated[str | None, typer.Option(help="model preset (default: training's, d1d2n)")] = None,
    image_size: Annotated[int, typer.Option(help="square camera image side")] = 84,
    agents: Annotated[int, typer.Option(help="agent processes")] = 2,
    predictors: Annotated[int, typer.Option(help="predictor threads")] = 1,
    trainers: Annotated[int, typer.Option(help="trainer threads")] = 1,
    robots: Annotated[int, typer.Option(help="robots per agent process")] = 12,
    seconds: Annotated[float, typer.Option(help="measured seconds of each training run")] = 60.0,
    warmup: Annotated[float, typer.Option(help="seconds of each training run before measuring")] = 20.0,
    try_counts: Annotated[
        list[str] | None,
        typer.Option("--try", help="more counts to run, AGENTS,PREDICTORS,TRAINERS or A,P,T,ROBOTS (repeatable)"),
    ] = None,
    compare: Annotated[
        str | None, typer.Option(help="first benchmark this commit of the project (its default counts) for a ratio")
    ] = None,
    minutes: Annotated[
        int | None, typer.Option(help="instead: one run this long, measured minute by minute (kept in --run-dir)")
    ] = None,
    run_dir: Annotated[Path, typer.Option(help="folder of the --minutes run")] = Path("runs/bench-long"),
    profile_at: Annotated[
        list[float] | None, typer.Option(help="with --minutes: py-spy the server and an agent at this minute")
    ] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="any other config field, KEY=VALUE")] = None,
    json_path: JsonOption = None,
) -> None:
    """Training frames/s against the bound cores / (env + prediction + training ms per frame); with
    --minutes, one long run's frames/s and CPU per frame minute by minute, first quarter against last."""
    from pydantic import ValidationError

    from navga3c.bench.train_bench import COUNT_FIELDS, main
    from navga3c.ga3c.config import TrainConfig

    try:
        config = TrainConfig(
            image_size=image_size, agents=agents, predictors=predictors, trainers=trainers, robots_per_agent=robots,
            **({"model": model} if model else {}), **parse_sets(set_),
        )  # fmt: skip
    except ValidationError as err:
        raise fail(f"invalid training config:\n{err}", 2) from None
    if minutes is not None:
        from navga3c.bench.long_bench import main as long_main

        long_main(json_path, config, minutes, run_dir, profile_at or [])
        return
    extra = []
    for item in try_counts or []:
        try:
            values = [int(v) for v in item.split(",")]
            if len(values) not in (3, 4):
                raise ValueError
            extra.append(TrainConfig(**{**config.model_dump(), **dict(zip(COUNT_FIELDS, values, strict=False))}))
        except (ValueError, ValidationError):
            expected = "AGENTS,PREDICTORS,TRAINERS[,ROBOTS] such as 4,1,1 or 2,1,1,4"
            raise fail(f"--try {item!r}: expected {expected}", 2) from None
    try:
        main(json_path, config, compare, seconds=seconds, warmup=warmup, extra_configs=extra)
    except ValueError as err:
        raise fail(str(err), 2) from None


@bench_app.command("ray")
def bench_ray(
    model: Annotated[str | None, typer.Option(help="model preset (default: training's, d1d2n)")] = None,
    seconds: Annotated[float, typer.Option(help="measured seconds of each training run")] = 60.0,
    warmup: Annotated[float, typer.Option(help="seconds of each training run before measuring")] = 20.0,
    rounds: Annotated[int, typer.Option(help="runs without and with Ray, alternating")] = 2,
    minutes: Annotated[
        float | None, typer.Option(help="then train this long on the cluster, losing a worker node halfway")
    ] = None,
    run_dir: Annotated[Path | None, typer.Option(help="folder to keep the long run in")] = None,
    json_path: JsonOption = None,
) -> None:
    """Training frames/s with the agents as Ray actors on a local 3-node cluster against the same counts
    without Ray, back to back; with --minutes, memory, node loss and recovery over a long run."""
    from navga3c.bench.ray_bench import main
    from navga3c.ga3c.config import TrainConfig

    config = TrainConfig(**({"model": model} if model else {}))
    main(json_path, config, seconds=seconds, warmup=warmup, rounds=rounds, minutes=minutes, out=run_dir)


@bench_app.command("ros")
def bench_ros(
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
    processes: Annotated[int, typer.Option(help="environment processes (ROS: one master each)")] = 3,
    seconds: Annotated[float, typer.Option(help="duration of each run")] = 10.0,
    base_port: Annotated[int, typer.Option(help="first port tried for the masters")] = DEFAULT_BASE_PORT,
    json_path: JsonOption = None,
) -> None:
    """Steps/s over ROS (one master per env) against the embedded env, same processes, in one run."""
    from navga3c.bench.ros_bench import main

    main(json_path, image_size=image_size, processes=processes, seconds=seconds, base_port=base_port)


@bench_app.command("ros2")
def bench_ros2(
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
    processes: Annotated[int, typer.Option(help="environment processes (ROS 2: one domain each)")] = 3,
    seconds: Annotated[float, typer.Option(help="duration of each run")] = 10.0,
    base_domain: Annotated[int, typer.Option(help="ROS_DOMAIN_ID of the first simulator")] = DEFAULT_BASE_DOMAIN,
    json_path: JsonOption = None,
) -> None:
    """Steps/s over ROS 2 (one DDS domain per env) against the embedded env, same processes, in one run."""
    from navga3c.bench.ros_bench import main

    main(json_path, image_size=image_size, processes=processes, seconds=seconds, base_domain=base_domain,
         backend="ros2")  # fmt: skip
