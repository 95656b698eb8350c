"""What every command shares: the error exit, ``--set KEY=VALUE`` parsing and the common options."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

MapOption = Annotated[str, typer.Option(help="shipped map name or path of a map .yaml file")]
JsonOption = Annotated[Path | None, typer.Option("--json", help="write the results to this JSON file")]


def fail(message: str, code: int = 1) -> typer.Exit:
    """Print ``error: message`` in red on stderr; raise what this returns to exit with ``code``."""
    typer.secho(f"error: {message}", fg="red", err=True)
    return typer.Exit(code)


def parse_sets(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` options as config fields (values parsed as YAML: numbers, booleans, strings)."""
    import yaml

    from navga3c.ga3c.config import merged

    fields: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep:
            raise fail(f"--set {item!r}: expected KEY=VALUE (KEY may be nested: reward.kind=path)", 2)
        *parents, name = key.replace("-", "_").split(".")
        field: dict[str, Any] = {name: yaml.safe_load(value)}
        for parent in reversed(parents):
            field = {parent: field}
        fields = merged(fields, field)
    return fields
