#!/usr/bin/env bash
# The exact commands that trained the bundled CGDenoiser weights (small configuration; full, MKCR-only
# and NRTC-only variants), one after the other, on one CPU thread. Re-running resumes each run from its
# last checkpoint. Data: SynthDark 'enhanced' pairs, 128 x 128, 576 train / 64 val, seed 0.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-/work/dn_data/synthdark-enhanced-128}
RUNS=${RUNS:-/work/dn_runs/800}
if [ ! -d "$DATA" ]; then
  .venv/bin/nighttrack data synth-pairs --out "$DATA" --count 640 --size 128 --mode enhanced --seed 0 --val-fraction 0.1
fi
for variant in full mkcr nrtc; do
  .venv/bin/nighttrack train denoiser cgd --data "$DATA" --out "$RUNS/cgd-small-$variant" \
    --config small --variant "$variant" --preset cpu-small --threads 1 --val-limit 32 --no-progress
done
