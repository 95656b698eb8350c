"""The ``navga3c`` command line."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

import navga3c  # noqa: F401  (rendering defaults and Gymnasium ids)

app = typer.Typer(help="Mobile robot navigation with GA3C and supervised auxiliary tasks.", no_args_is_help=True)
bench_app = typer.Typer(help="Benchmarks: print a table and write JSON with --json.", no_args_is_help=True)
app.add_typer(bench_app, name="bench")

MapOption = Annotated[str, typer.Option(help="shipped map name or path of a map .yaml file")]
JsonOption = Annotated[Path | None, typer.Option("--json", help="write the results to this JSON file")]


@app.command()
def show(
    map: MapOption = "corridor",
    out: Annotated[Path, typer.Option(help="folder for the PNGs")] = Path("show"),
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
) -> None:
    """Write PNGs of a map's top-down view and of the camera, depth and depth label at the start pose."""
    from navga3c.show import show as write_pictures

    for path in write_pictures(map, out, image_size):
        typer.echo(f"wrote {path}")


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


# ROS 1 commands (issue 5): defined in navga3c/ros/cli.py, which imports ROS only when a command runs.
from navga3c.ros.cli import bench_ros, ros_drive, ros_sim  # noqa: E402

app.command("ros-sim")(ros_sim)
app.command("ros-drive")(ros_drive)
bench_app.command("ros")(bench_ros)
