#!/usr/bin/env bash
# Train the chain's three networks the way the bundled weights were trained, one command:
#   1. SynthDark v9 data: 48 training sequences (seed 101; the tracker sees their day copies only, DCE++
#      their night frames), 2,400 scene pairs (seed 202) for the denoiser, 12 validation sequences (seed 303);
#   2. the daylight SiamRPN++ alex-narrow tracker;
#   3. DCE++ (zero-reference, preset dce-night) on the night frames;
#   4. CGD small-fast, full / MKCR-only / NRTC-only, on the DCE++ output of the scene pairs (256 x 256),
#      trained through the stage's eighth resolution with a feature term on the daylight tracker's
#      backbone maps (preset cpu-chain-fast; the bundled cgd/small-fast*).
# Every step resumes from its checkpoint (or skips when its output exists): run it again after an
# interruption. Outputs go to $RUNS (default runs/chain).
#
#   bash scripts/train_chain.sh                 # CPU: the bundled recipe (about 1.5 h on 2 busy cores)
#   DEVICE=cuda bash scripts/train_chain.sh     # GPU: longer training, bigger batches (its time on a
#                                               # GPU is not measured)
#   SMOKE=1 bash scripts/train_chain.sh         # a few steps of everything (checks the script: ~3 min)
#
# Other settings: STAGES (default "tracker dce cgd": a subset trains only those; a stage left out is
# replaced by the bundled weights, e.g. STAGES=cgd trains the denoisers for the bundled tracker and
# DCE++), VARIANTS (default "full mkcr nrtc"), CGD_RECIPE (default "fast": small-fast through eighth,
# the bundled cgd/small-fast*; "quarter": small through quarter, preset cpu-chain-task, the earlier
# cgd/small*; "eighth": small through eighth, cgd/small-eighth), WORKERS (data-generation processes, default 2),
# OFFICIAL_DCE (the official DCE++ Epoch99.pth: its rows are added to the DCE++ evaluation), and NT
# (the nighttrack command). Every step is a `nighttrack` command, so the script runs wherever the package
# is installed: with NT unset, the `nighttrack` on the PATH, else (in a checkout) the one of the venv that
# scripts/setup.sh creates; PY (a Python with nighttrack installed) gives NT="$PY -m nighttrack".
set -euo pipefail
if [ -z "${NT:-}" ] && [ -n "${PY:-}" ]; then
  NT="$PY -m nighttrack"
elif [ -z "${NT:-}" ] && command -v nighttrack >/dev/null; then
  NT=nighttrack
elif [ -z "${NT:-}" ]; then
  cd "$(dirname "$0")/.."
  bash scripts/setup.sh >/dev/null
  NT=.venv/bin/nighttrack
fi
DEVICE=${DEVICE:-cpu}
RUNS=${RUNS:-runs/chain}
SMOKE=${SMOKE:-0}
STAGES=${STAGES:-tracker dce cgd}
VARIANTS=${VARIANTS:-full mkcr nrtc}
CGD_RECIPE=${CGD_RECIPE:-fast}
WORKERS=${WORKERS:-2}
mkdir -p "$RUNS"
has() { [[ " $1 " == *" $2 "* ]]; }
TRACKER_W=siamrpnpp/alex-narrow-day  # the bundled weights, by their registered names
DCE_W=dce/night

if [ "$SMOKE" = 1 ]; then
  SEQ=2; FRAMES=12; PAIRS=40; VALSEQ=2; VALFRAMES=10
  TRACK_SET=(--set epochs=1 --set warmup_epochs=0 --set pairs_per_epoch=32 --set batch_size=8)
  DCE_SET=(--steps 4); CGD_SET=(--steps 4)
elif [ "$DEVICE" = cuda ]; then
  SEQ=48; FRAMES=80; PAIRS=2400; VALSEQ=12; VALFRAMES=40
  # 4x the pairs in bigger batches; DCE++ and CGD 4x the steps
  TRACK_SET=(--set epochs=10 --set warmup_epochs=1 --set batch_size=64 --set pairs_per_epoch=6400)
  DCE_SET=(--steps 6000 --batch-size 16); CGD_SET=(--steps 6000)
else
  SEQ=48; FRAMES=80; PAIRS=2400; VALSEQ=12; VALFRAMES=40
  TRACK_SET=(--set epochs=5 --set warmup_epochs=1); DCE_SET=(); CGD_SET=()
fi

data() {  # out, sequences, frames, seed
  [ -f "$1/synthdark.json" ] || $NT data synth-benchmark --out "$1" --preset mini --sequences "$2" \
    --frames "$3" --seed "$4" --workers "$WORKERS"
}
if has "$STAGES" tracker || has "$STAGES" dce; then
  data "$RUNS/sd-train-s101" "$SEQ" "$FRAMES" 101
  data "$RUNS/sd-val-s303" "$VALSEQ" "$VALFRAMES" 303
fi
if has "$STAGES" cgd; then
  [ -f "$RUNS/pairs-scene-s202/pairs.json" ] || $NT data synth-pairs --out "$RUNS/pairs-scene-s202" \
    --count "$PAIRS" --size 256 --mode scene --seed 202 --val-fraction 0.05 --workers "$WORKERS"
fi

# the daylight tracker
if has "$STAGES" tracker; then
  $NT train tracker siamrpnpp --variant alex-narrow --data "$RUNS/sd-train-s101/day" --out "$RUNS/tracker-day" \
    --preset siamrpnpp-cpu --precision fp32 --seed 0 --device "$DEVICE" "${TRACK_SET[@]}" \
    --checkpoint-every 25 --log-every 5 --no-progress
  TRACKER_W="$RUNS/tracker-day/model.safetensors"
fi

# DCE++ on the night frames
if has "$STAGES" dce; then
  [ -f "$RUNS/dce-images/chain-pairs.json" ] || $NT data chain-pairs enhancer-images \
    --benchmark "$RUNS/sd-train-s101" --stride 8 --out "$RUNS/dce-images"
  $NT train enhancer dce --images "$RUNS/dce-images" --out "$RUNS/dce-night" --preset dce-night --seed 0 \
    --no-progress "${DCE_SET[@]}"
  [ -f "$RUNS/enh-val-s303/chain-pairs.json" ] || $NT data chain-pairs enhancer-pairs \
    --benchmark "$RUNS/sd-val-s303" --stride 10 --size 320 --out "$RUNS/enh-val-s303"
  $NT enhance-eval --pairs "$RUNS/enh-val-s303" --ours "$RUNS/dce-night/final.safetensors" \
    ${OFFICIAL_DCE:+--official "$OFFICIAL_DCE"} --json "$RUNS/dce-night/eval_synthdark_v9.json"
  DCE_W="$RUNS/dce-night/final.safetensors"
fi

# CGD on what the chain's denoiser sees: this DCE++'s output on the scene pairs, at full size; the
# network runs at an eighth of it (the stage's eighth resolution; quarter for CGD_RECIPE=quarter) and a
# feature term keeps what this tracker correlates
if has "$STAGES" cgd; then
  [ -f "$RUNS/cgd-pairs-dce-full/chain-pairs.json" ] || $NT data chain-pairs cgd-pairs \
    --benchmark "$RUNS/pairs-scene-s202" --enhancer dce --enhancer-weights "$DCE_W" --out "$RUNS/cgd-pairs-dce-full"
  case "$CGD_RECIPE" in
    fast) config=small-fast; recipe=(--preset cpu-chain-fast) ;;
    quarter) config=small; recipe=(--preset cpu-chain-task --resolution quarter) ;;
    eighth) config=small; recipe=(--preset cpu-chain-fast) ;;
    *) echo "CGD_RECIPE: expected fast, quarter or eighth, got '$CGD_RECIPE'" >&2; exit 2 ;;
  esac
  for variant in $VARIANTS; do
    out="$RUNS/cgd-$CGD_RECIPE-$variant"
    $NT train denoiser cgd --data "$RUNS/cgd-pairs-dce-full" --out "$out" --config "$config" --variant "$variant" "${recipe[@]}" \
      --feature-weight 1 --feature-tracker siamrpnpp/alex-narrow --feature-tracker-weights "$TRACKER_W" \
      --threads 1 --val-limit 60 --device "$DEVICE" --no-progress "${CGD_SET[@]}"
  done
fi
echo "done ($STAGES): tracker $TRACKER_W, DCE++ $DCE_W, denoisers $RUNS/cgd-*/model.safetensors"
