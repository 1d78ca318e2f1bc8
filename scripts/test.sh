#!/usr/bin/env bash
# Set up the environment, then lint (ruff check + format check), check the layers and run the test suite.
# Extra arguments go to pytest (e.g. scripts/test.sh -k ope).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/python scripts/check_layers.py  # kernel < plug-ins < app, plug-ins apart, no import circle
.venv/bin/python -m pytest "$@"
