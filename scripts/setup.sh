#!/usr/bin/env bash
# Set up (or refresh) the project's virtual environment in .venv; safe to run again.
# - Keeps a torch that is already importable: the venv sees the system's site-packages.
# - Otherwise installs torch 2.13.0 (on this machine kind its CPU build lies on the local disk; an
#   unpinned torch would pull a multi-GB CUDA build). Override with TORCH_SPEC="torch==X".
# - Installs nighttrack in editable mode with its dev tools (pytest, ruff).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv --system-site-packages .venv
fi
VPY=.venv/bin/python
if ! "$VPY" -c "import torch" >/dev/null 2>&1; then
  "$VPY" -m pip install -q "${TORCH_SPEC:-torch==2.13.0}" 2>&1 | grep -v -E "^WARNING: Location .* is ignored" || true
  "$VPY" -c "import torch" || { echo "setup failed: torch did not install (see pip output above)" >&2; exit 1; }
fi
stamp=.venv/.nighttrack-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  "$VPY" -m pip install -q -e ".[dev]" 2>&1 | grep -v -E "^WARNING: Location .* is ignored" || true
  "$VPY" -c "import nighttrack, torch, cv2, kornia" || { echo "setup failed: see pip output above" >&2; exit 1; }
  touch "$stamp"
fi
