#!/usr/bin/env bash
# Set up the environment, then lint (ruff check + format check) and run the test suite.
# Extra arguments go to pytest (e.g. scripts/test.sh -k ope).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/python -m pytest "$@"
