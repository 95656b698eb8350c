"""``navga3c maps`` and ``navga3c show``: procedural maps written in the map format, pictures of a map and of
what the robot senses on it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from navga3c.commands.common import MapOption, fail, parse_sets

maps_app = typer.Typer(help="Procedural maps: corridors, loops, dead ends, junctions, rooms.", no_args_is_help=True)


@maps_app.command("generate")
def maps_generate(
    seed: Annotated[int, typer.Option(help="map seed (0-999: the test maps, 1000-1999: the validation maps)")],
    out: Annotated[Path | None, typer.Option(help="map file to write (default: print it)")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="generator setting KEY=VALUE (docs/maps.md), e.g. max_size_m=12")
    ] = None,
) -> None:
    """Write the procedural map of a seed in the map format; `navga3c show --map FILE` draws it."""
    from pydantic import ValidationError

    from navga3c.sim.maps import MapError
    from navga3c.sim.procedural import GeneratorConfig, generate, generate_text

    try:
        config = GeneratorConfig(**parse_sets(set_))
        world = generate(seed, config)
    except ValidationError as err:
        raise fail(f"invalid generator setting:\n{err}", 2) from None
    except MapError as err:
        raise fail(str(err)) from None
    text = generate_text(seed, config)
    if out is None:
        typer.echo(text, nl=False)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    typer.echo(f"wrote {out}: {world.width:.1f} x {world.height:.1f} m, {int(world.free_mask().sum())} free cells")


def show(
    map: MapOption = "corridor",
    out: Annotated[Path, typer.Option(help="folder for the PNGs")] = Path("show"),
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
    randomized: Annotated[int, typer.Option(help="also this many start-pose views under domain randomization")] = 0,
) -> None:
    """Write PNGs of a map's top-down view and of the camera, depth and depth label at the start pose."""
    from navga3c.show import show as write_pictures
    from navga3c.show import show_randomized
    from navga3c.sim.maps import MapError

    try:
        paths = write_pictures(map, out, image_size)
        if randomized:
            paths.append(show_randomized(map, out / "randomized.png", randomized, image_size))
    except MapError as err:
        raise fail(str(err)) from None
    for path in paths:
        typer.echo(f"wrote {path}")
