#!/usr/bin/env bash
# Set up, lint, type-check and run the whole test suite (what CI runs). pytest's "no tests" (exit 5) fails too.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy  # the package's and the benchmarks' annotations, checked ([tool.mypy] in pyproject.toml)
# Arguments go to one plain pytest run. Without them the whole suite runs in two passes: the tests that hold
# no wall-clock promise two at a time (pytest-xdist, each file on one worker: a file's tests share fixtures),
# then those marked alone (they promise to stop or fail within seconds) with nothing beside them.
if [ $# -gt 0 ]; then
    exec .venv/bin/python -m pytest "$@"
fi
workers=$(($(nproc) < 2 ? 1 : 2))
.venv/bin/python -m pytest -n "$workers" --dist loadfile -m "not alone"
.venv/bin/python -m pytest -m alone
