"""Shared output of the benchmarks: a rich table on the terminal and a JSON file."""

from __future__ import annotations

import contextlib
import json
import os
import platform
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import psutil
from rich.console import Console
from rich.table import Table


def machine() -> dict[str, Any]:
    return {"cpu_cores": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()}


def processes_rss_mb(processes: Iterable[psutil.Process]) -> float:
    """Summed resident memory of ``processes`` in MB (those that have ended count 0)."""
    total = 0
    for process in processes:
        with contextlib.suppress(psutil.NoSuchProcess):
            total += process.memory_info().rss
    return total / 2**20


def report(title: str, rows: list[dict[str, Any]], summary: dict[str, Any], json_path: Path | None) -> None:
    """Print ``rows`` as a table (columns from the first row) and write everything to ``json_path``."""
    table = Table(title=title)
    for column in rows[0]:
        table.add_column(column, justify="right")
    for row in rows:
        table.add_row(*(f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.values()))
    console = Console()
    console.print(table)
    for key, value in summary.items():
        console.print(f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}")
    if json_path is not None:
        result = {"benchmark": title, "time": time.strftime("%Y-%m-%dT%H:%M:%S"), "machine": machine(),
                  "summary": summary, "rows": rows}  # fmt: skip
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(result, indent=2))
        console.print(f"wrote {json_path}")
