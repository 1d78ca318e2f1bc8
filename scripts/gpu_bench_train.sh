#!/usr/bin/env bash
# On a GPU machine, in one call of under 10 minutes: the GPU speed table and the bundled CGD recipe
# trained on the GPU.
#   1. installs this package offline into /tmp/site beside the machine's torch (it needs torch, OpenCV,
#      scikit-image, PyYAML and safetensors; neither step imports kornia or PyWavelets);
#   2. nighttrack bench --part gpu (CGD official at 256 x 256, the tracker step and the chain; fp32 /
#      fp16 / bf16; eager, torch.compile, CUDA graphs) -> $OUT/bench_gpu.json and bench_gpu.txt;
#   3. the bundled CGD recipe trained on the GPU for 4x the CPU iterations (scripts/train_chain.sh with
#      STAGES=cgd VARIANTS=full: the bundled tracker and DCE++ stay), its data made with 16 workers
#      -> $OUT/cgd-gpu-full.safetensors, train.json and log.csv, and train_chain.txt.
# Each step has its own time limit, so a slow step cannot take the other's results with it; whatever is in
# $OUT stays when the call is cut short. Evaluate the weights on a tuning split first and, only if they
# are chosen, once on the held-out splits (docs/denoisers.md says how).
#
#   on the GPU machine:  bash scripts/gpu_bench_train.sh     (QUICK=1: bench --part gpu --quick, SMOKE training)
#   a check of the script on a CPU (a few minutes; step 2 needs CUDA and says so in bench_gpu.txt):
#                 OUT=/tmp/gpu-bench-train PY=.venv/bin/python DEVICE=cpu QUICK=1 bash scripts/gpu_bench_train.sh
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/gpu-bench-train}
DEVICE=${DEVICE:-cuda}
QUICK=${QUICK:-0}
BENCH_S=${BENCH_S:-150}  # seconds for step 2
TRAIN_S=${TRAIN_S:-380}  # seconds for step 3
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1

if [ -z "${PY:-}" ]; then  # the device machine: its python3 holds torch; install the package beside it
  PY=python3
  "$PY" -m pip install -q --no-deps --no-build-isolation --no-index --target /tmp/site . || {
    echo "gpu_bench_train: installing the package into /tmp/site failed"
    exit 2
  }
  export PYTHONPATH=/tmp/site${PYTHONPATH:+:$PYTHONPATH}
fi
"$PY" -c "import torch, nighttrack; print('torch', torch.__version__, 'cuda', torch.cuda.is_available())" \
  | tee "$OUT/env.txt"
[ "$DEVICE" != cuda ] || nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv >>"$OUT/env.txt" 2>&1

quick=()
[ "$QUICK" = 1 ] && quick=(--quick --no-compile)
timeout "$BENCH_S" "$PY" -m nighttrack bench --part gpu --device "$DEVICE" --json "$OUT/bench_gpu.json" \
  "${quick[@]}" >"$OUT/bench_gpu.txt" 2>&1
echo "bench --part gpu: exit $? (output in $OUT/bench_gpu.txt)"

RUNS=/tmp/chain-gpu
smoke=0
[ "$QUICK" = 1 ] && smoke=1
PY="$PY" NT="$PY -m nighttrack" DEVICE="$DEVICE" RUNS="$RUNS" STAGES=cgd VARIANTS=full WORKERS=16 SMOKE=$smoke \
  timeout "$TRAIN_S" bash scripts/train_chain.sh >"$OUT/train_chain.txt" 2>&1
echo "train_chain: exit $? (output in $OUT/train_chain.txt)"
# the finished model, else the newest checkpoint (a cut-short run is resumed by running again)
model="$RUNS/cgd-fast-full/model.safetensors"
[ -f "$model" ] || model="$RUNS/cgd-fast-full/checkpoint.pt"
[ -n "$model" ] && [ -f "$model" ] && cp "$model" "$OUT/cgd-gpu-full.${model##*.}"
for f in train.json log.csv; do
  [ -f "$RUNS/cgd-fast-full/$f" ] && cp "$RUNS/cgd-fast-full/$f" "$OUT/$f"
done
ls -la "$OUT"
