#!/usr/bin/env bash
# The chain on CUDA (CGD official at 256^2, tracker step, whole chain; fp32 / fp16 / bf16; eager,
# torch.compile and CUDA graphs): see scripts/bench_gpu.py. Usage: scripts/bench_gpu.sh [--quick] [--json F]
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-.venv/bin/python}"
[ -x "$PY" ] || PY=python
exec "$PY" scripts/bench_gpu.py "$@"
