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
# opencv-contrib-python-headless (a dependency) and opencv-python-headless both install cv2/: with the
# plain one present, pip would leave a mixed cv2 (no tracking module). Remove the plain one first; if the
# contrib one was there too, its files under cv2/ went with it: install it again.
if "$VPY" -m pip show -q opencv-python-headless >/dev/null 2>&1; then
  "$VPY" -m pip uninstall -q -y opencv-python-headless 2>&1 | grep -v -E "^WARNING: Location .* is ignored" || true
  contrib=$("$VPY" -m pip show opencv-contrib-python-headless 2>/dev/null | sed -n 's/^Version: //p' || true)
  if [ -n "$contrib" ]; then
    "$VPY" -m pip install -q --force-reinstall --no-deps "opencv-contrib-python-headless==$contrib" 2>&1 \
      | grep -v -E "^WARNING: Location .* is ignored" || true
  fi
  rm -f .venv/.nighttrack-installed
fi
stamp=.venv/.nighttrack-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  "$VPY" -m pip install -q -e ".[dev]" 2>&1 | grep -v -E "^WARNING: Location .* is ignored" || true
  "$VPY" -c "import nighttrack, torch, cv2, kornia; cv2.TrackerCSRT_Params" || { echo "setup failed: see pip output above" >&2; exit 1; }
  touch "$stamp"
fi
