#!/usr/bin/env bash
# How checkpoints/ was made: the demo dataset, DON and DON+Soft trained on a CPU, their
# benchmark on the demo's clutter scenes, and the fp16 checkpoints with model cards.
# About 40 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
common="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --checkpoint-every 100 \
  --iterations 1000"

$V/cadon-viz demo --no-serve                 # data/demo (generate, reconstruct, check)
$V/cadon-viz train data/demo --variant don --out runs/demo/don $common
$V/cadon-viz train data/demo --variant don-soft --out runs/demo/don-soft $common \
  --class-aware.featuriser contrastive
$V/cadon-viz benchmark data/demo --out results/demo/keypoints.json --frames-per-scene 4
$V/cadon-viz eval correspondence --benchmark results/demo/keypoints.json \
  --models runs/demo/don runs/demo/don-soft --daisy --out results/demo/correspondence
$V/cadon-viz ship runs/demo/don --out checkpoints/don_demo \
  --metrics results/demo/correspondence/metrics.json
$V/cadon-viz ship runs/demo/don-soft --out checkpoints/don_soft_demo \
  --metrics results/demo/correspondence/metrics.json
cp runs/demo/don-soft/graph.npz checkpoints/graph_demo.npz
