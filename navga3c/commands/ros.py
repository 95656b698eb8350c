"""``navga3c ros-sim`` and ``navga3c ros-drive``: the simulator as a ROS node, and a trained policy driving a
robot from live ROS topics; ``navga3c ros2-sim`` and ``navga3c ros2-drive``: the same over ROS 2. Nothing here imports
rospy or DDS at import time, so ``navga3c --help`` works without either.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from navga3c.commands.common import MapOption, fail

if TYPE_CHECKING:
    from navga3c.ros.driving import Driver, TrainedPolicy

MasterOption = Annotated[str, typer.Option(help="ROS master URI")]


def ros_sim(
    port: Annotated[int, typer.Option(help="port of the ROS master (started here if none answers)")] = 11311,
    map: MapOption = "corridor",
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
    home: Annotated[Path | None, typer.Option(help="ROS_HOME for the master and node logs")] = None,
) -> None:
    """Run the simulator as a ROS node with a Gazebo turtlebot's topics and services (see docs/ros.md)."""
    from navga3c.ros import RosError
    from navga3c.ros.master import master_uri, wait_for_master
    from navga3c.ros.processes import port_is_free, start_master
    from navga3c.ros.sim_node import SimNodeSpec, run_sim_node
    from navga3c.sim.scene import SimConfig

    uri, master = master_uri(port), None
    home = home or Path(tempfile.gettempdir()) / f"navga3c-ros-sim-{port}"
    try:
        spec = SimNodeSpec(master_uri=uri, map=map, sim=SimConfig(image_width=image_size, image_height=image_size))
        try:
            wait_for_master(uri, 0.5)
            typer.echo(f"simulator node on the running master {uri}")
        except RosError:
            if not port_is_free(port):
                raise RosError(f"port {port} is in use by something that is not a ROS master") from None
            _, master = start_master([port], home)
            typer.echo(f"started a ROS master on {uri} (pid {master.pid}, logs in {home})")
        run_sim_node(spec, home / f"ros-{port}")
    except (RosError, ValueError) as err:
        raise fail(str(err)) from None
    except KeyboardInterrupt:
        pass
    finally:
        if master is not None:
            master.stop()


def _drive(
    connect: Callable[[TrainedPolicy], Driver], run_dir: Path, steps: int, period: float, device: str, shield: bool
) -> None:
    """Load the run's policy, drive with it, print what it did; every failure one clear error."""
    from navga3c.ga3c.checkpoint import CheckpointError
    from navga3c.ros import RosError
    from navga3c.ros.driving import load_policy

    try:
        trained = load_policy(run_dir, device)
        result = connect(trained).drive(trained, steps, period, shield)
    except (RosError, CheckpointError, FileNotFoundError, ValueError) as err:
        raise fail(str(err)) from None
    typer.echo(
        f"drove {result.steps} steps, {result.distance:.2f} m, reward {sum(result.rewards):.2f}"
        + (f", {result.overridden} actions replaced by the shield" if shield else "")
        + (", stopped at a wall" if result.collided else "")
    )


RunDirArgument = Annotated[Path, typer.Argument(help="run folder written by navga3c train")]
StepsOption = Annotated[int, typer.Option(help="control periods to drive at most")]
PeriodOption = Annotated[float, typer.Option(help="seconds per command on a robot; 0: lock-step with the sim")]
DeviceOption = Annotated[str, typer.Option(help="torch device")]
ShieldOption = Annotated[
    bool,
    typer.Option(help="behind the lidar safety shield: an action the scan sees blocked becomes the nearest clear one"),
]


def ros_drive(
    run_dir: RunDirArgument,
    master: MasterOption = "http://localhost:11311",
    steps: StepsOption = 1000,
    period: PeriodOption = 0.0,
    device: DeviceOption = "cpu",
    shield: ShieldOption = False,
) -> None:
    """Drive with a trained policy on live topics (camera, odometry, scan in; /cmd_vel out) until a wall is hit."""

    def driver(trained: TrainedPolicy) -> Driver:
        from navga3c.ros.drive import RosDriver

        return RosDriver(master, sim=trained.sim, reward=trained.reward)

    _drive(driver, run_dir, steps, period, device, shield)


def ros2_drive(
    run_dir: RunDirArgument,
    domain: Annotated[int, typer.Option(help="ROS_DOMAIN_ID of the robot or simulator")] = 0,
    steps: StepsOption = 1000,
    period: PeriodOption = 0.0,
    device: DeviceOption = "cpu",
    shield: ShieldOption = False,
) -> None:
    """Drive with a trained policy on live ROS 2 topics (camera, odometry, scan in; /cmd_vel out) until a wall is
    hit; DDS on this machine only unless CYCLONEDDS_URI says otherwise (docs/ros2.md)."""

    def driver(trained: TrainedPolicy) -> Driver:
        from navga3c.ros2.drive import Ros2Driver

        return Ros2Driver(domain, sim=trained.sim, reward=trained.reward)

    _drive(driver, run_dir, steps, period, device, shield)


def ros2_sim(
    domain: Annotated[int, typer.Option(help="ROS_DOMAIN_ID to serve on (0..232)")] = 0,
    map: MapOption = "corridor",
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
) -> None:
    """Run the simulator as a ROS 2 participant on one domain, lock-step, with DDS on this machine only unless
    CYCLONEDDS_URI says otherwise (see docs/ros2.md). Ctrl-C stops it."""
    from navga3c.ros import RosError
    from navga3c.ros2.dds import require_free_domain
    from navga3c.ros2.sim_node import Ros2SimSpec, run_sim_node
    from navga3c.sim.scene import SimConfig

    try:
        spec = Ros2SimSpec(domain=domain, map=map, sim=SimConfig(image_width=image_size, image_height=image_size))
        require_free_domain(domain)
        typer.echo(f"simulator on ROS_DOMAIN_ID {domain} (map {map}, {image_size}×{image_size} camera)")
        run_sim_node(spec)
    except (RosError, ValueError) as err:
        raise fail(str(err)) from None
