"""The ``navga3c`` command line: the commands of :mod:`navga3c.commands` under one app."""

from __future__ import annotations

import typer

import navga3c  # noqa: F401  (rendering defaults and Gymnasium ids)
from navga3c.commands.bench import bench_app
from navga3c.commands.experiment import experiment_app, plot
from navga3c.commands.maps import maps_app, show
from navga3c.commands.ros import ros2_drive, ros2_sim, ros_drive, ros_sim
from navga3c.commands.training import eval_, train

app = typer.Typer(help="Mobile robot navigation with GA3C and supervised auxiliary tasks.", no_args_is_help=True)
app.command()(train)
app.command("eval")(eval_)
app.command()(show)
app.command()(plot)
app.command("ros-sim")(ros_sim)
app.command("ros-drive")(ros_drive)
app.command("ros2-sim")(ros2_sim)
app.command("ros2-drive")(ros2_drive)
app.add_typer(maps_app, name="maps")
app.add_typer(experiment_app, name="experiment")
app.add_typer(bench_app, name="bench")
