#!/usr/bin/env bash
# The paper-scale cans-books protocol on one GPU: ResNet-34, 640x480, 3,500 iterations at
# lr 1e-4 (decay 0.9 every 250), D = 16 (DIM), DON and DON+Soft, one seed, then the keypoint
# benchmark and the correspondence evaluation with intervals. Prints the time each stage took.
# Both train with the clutter recipe (scripts/clutter_recipe.sh, docs/results/clutter.md);
# CLUTTER=" " trains as the paper does. The evaluation describes the clutter scenes' frames at
# CLUTTER_SCALE (2) times the training size as well (each model again as NAME@clutterK, the
# reference DON at that scale; docs/results/clutter.md, *Object scale*); 1: as trained.
# OBJECT_CONTEXT (4): every model again as NAME+context, its clutter matches searched with the
# object context at that weight (docs/results/clutter.md, *Query-time object context*); 0: not.
#
#   scripts/gpu_protocol.sh                       # on a GPU machine (aimed at < 10 min)
#   ITERATIONS=3 WIDTH=160 HEIGHT=120 BACKBONE=resnet18 scripts/gpu_protocol.sh   # CPU smoke
#
# No ImageNet weights (none can be downloaded): the backbone starts from random weights.
# Outputs: $RUNS/{don,don-soft}, $RESULTS/{keypoints.json,correspondence/}, $RESULTS/times.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
ITERATIONS=${ITERATIONS:-3500}
WIDTH=${WIDTH:-640}
HEIGHT=${HEIGHT:-480}
BACKBONE=${BACKBONE:-resnet34}
BATCH=${BATCH:-4}
DIM=${DIM:-16}  # descriptor size of the CPU recipe (docs/results/report.md)
SEED=${SEED:-0}
DATA=${DATA:-/tmp/cb_${WIDTH}x${HEIGHT}}
RUNS=${RUNS:-runs/gpu/cb_${WIDTH}x${HEIGHT}}
RESULTS=${RESULTS:-results/gpu/cb_${WIDTH}x${HEIGHT}}
DEVICE=${DEVICE:-}
source scripts/clutter_recipe.sh
CLUTTER=${CLUTTER:-$CLUTTER_RECIPE}
CLUTTER_SCALE=${CLUTTER_SCALE:-2}
OBJECT_CONTEXT=${OBJECT_CONTEXT:-4}
scale_args=(--object-context "$OBJECT_CONTEXT") reference=don
if [ "$CLUTTER_SCALE" != 1 ]; then
  scale_args+=(--clutter-scales "$CLUTTER_SCALE") reference="don@clutter$CLUTTER_SCALE"
fi
mkdir -p "$RESULTS"
times="$RESULTS/times.txt"
: > "$times"
t0=$(date +%s)
stage() {  # stage NAME COMMAND...: runs it and records its wall time
  local name=$1 start
  shift
  start=$(date +%s)
  "$@"
  echo "$name $(( $(date +%s) - start )) s" | tee -a "$times"
}

if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee -a "$times"
fi
stage generate "$V/cadon-viz" generate --out "$DATA" --preset cans-books --seed 0 \
  --width "$WIDTH" --height "$HEIGHT"
device_arg=()
[ -n "$DEVICE" ] && device_arg=(--device "$DEVICE")
common=(--iterations "$ITERATIONS" --lr 1e-4 --batch-size "$BATCH" --seed "$SEED"
  --network.backbone "$BACKBONE" --network.no-imagenet --network.descriptor-dim "$DIM"
  --no-progress
  --checkpoint-every 500 "${device_arg[@]}")
read -ra clutter_args <<< "$CLUTTER"
common+=("${clutter_args[@]}")
stage train-don "$V/cadon-viz" train "$DATA" --variant don --out "$RUNS/don" "${common[@]}"
stage train-don-soft "$V/cadon-viz" train "$DATA" --variant don-soft --out "$RUNS/don-soft" \
  "${common[@]}"
stage benchmark "$V/cadon-viz" benchmark "$DATA" --out "$RESULTS/keypoints.json" \
  --frames-per-scene 4
stage eval "$V/cadon-viz" eval correspondence --benchmark "$RESULTS/keypoints.json" \
  --models "$RUNS/don" "$RUNS/don-soft" --reference "$reference" "${scale_args[@]}" \
  --out "$RESULTS/correspondence"
echo "total $(( $(date +%s) - t0 )) s" | tee -a "$times"
