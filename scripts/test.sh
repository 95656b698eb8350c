#!/usr/bin/env bash
# Set up, lint, type-check and run the whole test suite (what CI runs). pytest's "no tests" (exit 5) fails too.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy  # the package's annotations, checked ([tool.mypy] in pyproject.toml)
.venv/bin/python -m pytest "$@"
