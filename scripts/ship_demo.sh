#!/usr/bin/env bash
# How checkpoints/ was made: the demo dataset, DON and DON+Soft trained on a CPU with the
# recipe of docs/results/report.md (ResNet-18 from random weights, lr 1e-3, batch 1, D = 16)
# for 4,000 steps (ITERATIONS; docs/results/clutter.md, Object scale, items 4-5: on cans-books
# DON's and DON+Soft's clutter figures stop rising at about 4,000) and the clutter recipe of
# docs/results/clutter.md (half of the pairs with objects of other training sequences pasted
# over both images, background margin 2.0; it moves clicks off the background on both object
# sets there; CLUTTER=" " trains without), their
# benchmark on the demo's clutter scenes with intervals and the paired difference, where clicks
# land, and the fp16 checkpoints with model cards. The evaluations describe the clutter scenes'
# frames at 2x the training size as well (--clutter-scales 2, each model again as
# NAME@clutter2; `cadon-viz demo` serves them so). 34 minutes on the 2-core machine of the
# shipped run (the two trainings side by side); earlier machines ran at about half the speed.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
ITERATIONS=${ITERATIONS:-4000}
recipe="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --no-progress \
  --checkpoint-every 1000 --iterations $ITERATIONS --network.descriptor-dim 16 --seed 0"
source scripts/clutter_recipe.sh
CLUTTER=${CLUTTER:-$CLUTTER_RECIPE}
recipe="$recipe $CLUTTER"
clutter_note=${CLUTTER// /}  # empty when CLUTTER is blank
clutter_note=${clutter_note:+$CLUTTER}

$V/cadon-viz demo --no-serve                 # data/demo (generate, reconstruct, check)
$V/cadon-viz train data/demo --variant don --out runs/demo/don-d16 $recipe &
$V/cadon-viz train data/demo --variant don-soft --out runs/demo/don-soft-d16 $recipe &
wait
$V/cadon-viz benchmark data/demo --out results/demo/keypoints.json --frames-per-scene 4
$V/cadon-viz eval correspondence --benchmark results/demo/keypoints.json \
  --models runs/demo/don-d16 runs/demo/don-soft-d16 --daisy --reference don-d16@clutter2 \
  --clutter-scales 2 --out results/demo/correspondence
$V/cadon-viz eval landing data/demo --models runs/demo/don-d16 runs/demo/don-soft-d16 --daisy \
  --reference don-d16@clutter2 --clutter-scales 2 --out results/demo/landing
how="trained on a CPU on the demo generator (cadon-viz generate --preset demo --seed 0, \
160x120): resnet18 from random weights (no ImageNet here), D=16, $ITERATIONS steps, lr 1e-3, batch 1, \
seed 0, the recipe of docs/results/report.md, with clutter options: ${clutter_note:-none}. \
Made by scripts/ship_demo.sh."
$V/cadon-viz ship runs/demo/don-d16 --out checkpoints/don_demo \
  --metrics results/demo/correspondence/metrics.json --notes "Dense Object Nets (don) $how"
$V/cadon-viz ship runs/demo/don-soft-d16 --out checkpoints/don_soft_demo \
  --metrics results/demo/correspondence/metrics.json --notes "DON+Soft (don-soft) $how \
Similarity graph from the shape-colour featuriser (shipped as graph_demo.npz)."
cp runs/demo/don-soft-d16/graph.npz checkpoints/graph_demo.npz
