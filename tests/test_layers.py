"""The package's layers, from its import graph (every import, at module level or inside a function)."""

import ast
import subprocess
import sys
from pathlib import Path

import navga3c

PACKAGE = Path(navga3c.__file__).parent
FORBIDDEN = {  # layer → layers it must not import (commands, the command line, sits above them all)
    "ga3c": {"ros", "ros2", "bench", "experiments", "cluster", "evaluation", "commands"},
    "evaluation": {"ros", "ros2", "bench", "experiments", "cluster", "commands"},
    "ros": {"ros2", "bench", "experiments", "cluster", "commands"},
    "ros2": {"bench", "experiments", "cluster", "commands"},
    "envs": {"ga3c", "ros", "ros2", "bench", "experiments", "model", "cluster", "evaluation", "commands"},
    "sim": {"envs", "ga3c", "ros", "ros2", "bench", "experiments", "model", "cluster", "evaluation", "commands"},
    "model": {"ga3c", "ros", "ros2", "bench", "experiments", "cluster", "evaluation", "commands"},
    "experiments": {"cluster", "bench", "commands"},
    "cluster": {"bench", "commands"},
    "bench": {"commands"},
}


def imported_layers(path: Path) -> set[str]:
    layers = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "navga3c" and len(parts) > 1:
                layers.add(parts[1])
    return layers


def test_no_layer_imports_one_above_it():
    found = []
    for layer, forbidden in FORBIDDEN.items():
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            for bad in imported_layers(path) & forbidden:
                found.append(f"{path.relative_to(PACKAGE)} imports navga3c.{bad}")
    assert not found, "\n".join(found)


def test_the_check_sees_function_level_imports(tmp_path: Path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from navga3c.ros.fleet import ros_fleet\n    import navga3c.bench.report\n")
    assert imported_layers(module) == {"ros", "bench"}


def test_agent_processes_need_no_pytorch():
    """An agent process imports the agent, its launcher and the config; PyTorch stays out (memory, start-up)."""
    code = "import sys, navga3c.ga3c.agent, navga3c.ga3c.launch; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_agent_actors_need_no_pytorch():
    code = "import sys, navga3c.cluster.agents; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_ray_is_imported_only_with_ray():
    code = "import sys, navga3c.cli, navga3c.ga3c.server, navga3c.experiments.table1; sys.exit('ray' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_dds_is_imported_only_with_ros2():
    code = (
        "import sys, navga3c.cli, navga3c.ga3c.server, navga3c.commands.ros, navga3c.experiments.table1; "
        "sys.exit('cyclonedds' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
