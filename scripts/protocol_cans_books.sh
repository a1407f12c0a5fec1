#!/usr/bin/env bash
# The paper's protocol on the cans-books preset, scaled to 2 CPU cores: every command that made
# docs/results/report.md, in order. About an hour on 2 cores; on a GPU raise --iterations
# to the paper's 3,500, drop --width/--height, and use --network.backbone resnet34.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
DATA=${DATA:-/tmp/cb}
RUNS=${RUNS:-runs/cb}
RESULTS=${RESULTS:-results/cb}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}

$V/cadon-viz generate --out "$DATA" --preset cans-books --seed 0 --width 160 --height 120

common="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --no-progress \
  --checkpoint-every 100 --iterations 600"
graph="--class-aware.featuriser contrastive"
$V/cadon-viz train "$DATA" --variant don --out "$RUNS/don" $common
$V/cadon-viz train "$DATA" --variant don-soft --out "$RUNS/don-soft" $common $graph
$V/cadon-viz train "$DATA" --variant don-hard --out "$RUNS/don-hard" $common $graph \
  --class-aware.classes 5
$V/cadon-viz train "$DATA" --variant don-gt --out "$RUNS/don-gt" $common
$V/cadon-viz train "$DATA" --variant don-soft-gt --out "$RUNS/don-soft-gt" $common

$V/cadon-viz benchmark "$DATA" --out "$RESULTS/keypoints.json" --frames-per-scene 4
models=("$RUNS/don" "$RUNS/don-hard" "$RUNS/don-soft" "$RUNS/don-gt" "$RUNS/don-soft-gt")
$V/cadon-viz eval correspondence --benchmark "$RESULTS/keypoints.json" --models "${models[@]}" \
  --daisy --out "$RESULTS/correspondence"
$V/cadon-viz eval classify "$DATA" --featurisers raw resnet50-random contrastive \
  masked-descriptor --weights "$RUNS/don" --out "$RESULTS/classify"
$V/cadon-viz eval tsne "$DATA" --models "$RUNS/don" "$RUNS/don-gt" "$RUNS/don-hard" \
  "$RUNS/don-soft" --out "$RESULTS/tsne"
$V/cadon-viz report --results "$RESULTS" --out docs/results/report.md \
  --title "cans-books at CPU scale"
