#!/usr/bin/env bash
# Set up, lint and run the whole test suite (what CI runs). pytest's "no tests" (exit 5) fails too.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/python -m pytest "$@"
