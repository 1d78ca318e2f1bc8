#!/usr/bin/env bash
# Set up the environment, then run `nighttrack eval` with the given options
# (default: the full chain on the embedded SynthDark mini benchmark).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [ "$#" -eq 0 ]; then
  set -- --tracker siamrpnpp --enhancer dce --denoiser cgd --baselines
fi
exec .venv/bin/nighttrack eval "$@"
