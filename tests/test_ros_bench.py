"""``navga3c bench ros`` and ``bench ros2`` run both backends in one invocation and write their table as JSON."""

import json
from pathlib import Path

import pytest
from ros_support import require_ros
from typer.testing import CliRunner

from navga3c.cli import app


@pytest.mark.parametrize(("backend", "where"), [("ros", ["--base-port", "11521"]), ("ros2", ["--base-domain", "30"])])
def test_bench_over_ros_compares_with_embedded_and_writes_json(tmp_path: Path, backend: str, where: list[str]):
    if backend == "ros":
        require_ros()
    out = tmp_path / "bench.json"
    argv = ["bench", backend, "--processes", "1", "--seconds", "1", "--image-size", "32", *where]
    result = CliRunner().invoke(app, [*argv, "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    rows = {row["backend"]: row for row in data["rows"]}
    assert set(rows) == {"embedded", backend}
    for row in rows.values():
        assert row["steps"] > 10 and row["steps_per_s"] > 0 and 0 < row["median_ms"] <= row["p99_ms"]
        assert row["cpu_ms_per_step"] > 0
    summary = data["summary"]
    ratio = summary[f"{backend}_over_embedded"]
    assert ratio == rows[backend]["steps_per_s"] / rows["embedded"]["steps_per_s"]
    assert summary["bar"] == 0.5 and summary["passes"] == (ratio >= 0.5)
