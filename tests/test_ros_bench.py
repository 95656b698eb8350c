"""``navga3c bench ros`` runs both backends in one invocation and writes its table as JSON."""

import json
from pathlib import Path

from ros_support import require_ros
from typer.testing import CliRunner

require_ros()

from navga3c.cli import app  # noqa: E402


def test_bench_ros_compares_both_backends_and_writes_json(tmp_path: Path):
    out = tmp_path / "ros.json"
    argv = ["bench", "ros", "--processes", "1", "--seconds", "1", "--image-size", "32", "--base-port", "11521"]
    result = CliRunner().invoke(app, [*argv, "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    rows = {row["backend"]: row for row in data["rows"]}
    assert set(rows) == {"embedded", "ros"}
    for row in rows.values():
        assert row["steps"] > 10 and row["steps_per_s"] > 0 and 0 < row["median_ms"] <= row["p99_ms"]
        assert row["cpu_ms_per_step"] > 0
    summary = data["summary"]
    assert summary["ros_over_embedded"] == rows["ros"]["steps_per_s"] / rows["embedded"]["steps_per_s"]
    assert summary["bar"] == 0.5 and summary["passes"] == (summary["ros_over_embedded"] >= 0.5)
