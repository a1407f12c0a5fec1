#!/usr/bin/env bash
# The paper's protocol on the cans-books preset, scaled to 2 CPU cores: every command that made
# docs/results/report.md, in order, and the time the run took.
#
#   scripts/protocol_cans_books.sh                 # the report, then the recipe measurements
#   SKIP_RECIPE=1 scripts/protocol_cans_books.sh   # the report only
#
# This is the paper's training, which made the committed report. The same set with the clutter
# recipe (scripts/clutter_recipe.sh: DON and DON+Soft, its own runs and results folders, the
# same data and benchmark) is scripts/clutter_protocol.sh (docs/results/clutter.md).
#
# Part 1 (this script): the chosen recipe (ResNet-18 from random weights, 160x120, 1,000 steps
# at lr 1e-3, batch 1, D = 16), the five methods at three training seeds (DON+Hard = DON+GT at
# seeds 1 and 2, see below) and a fourth for three of them; the keypoint benchmark; the
# correspondence evaluation per seed (DAISY beside the seed-0 models); the seed table; where
# clicks land; the labelled benchmark; TSNE; the report. Trainings, then evaluations, run
# LANES (2) at a time with one thread each, longest first; each job's output is
# under $LOGS (runs/logs/protocol) and its time is printed as it ends. Part 2 (scripts/recipe_cans_books.sh, about
# 4 hours): the measurements the recipe was chosen from (D = 5: quality against steps, the
# ablation of the cross-sequence term, D = 16 against D = 5), summed up in the report's notes,
# and the classification of the graph's inputs, which does not depend on the descriptors
# (docs/results/cans-books/d5/report.md).
# On a GPU use scripts/gpu_protocol.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
DATA=${DATA:-/tmp/cb}
OUT=${OUT:-results/cb16}
LOGS=${LOGS:-runs/logs/protocol}
LANES=${LANES:-2}
start=$(date +%s)
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}  # LANES jobs side by side, one core each
export V DATA OUT LOGS
mkdir -p "$LOGS"

source scripts/jobs.sh  # job NAME COMMAND..., pool LINE...

job generate $V/cadon-viz generate --out "$DATA" --preset cans-books --seed 0 --width 160 \
  --height 120
# the graph the class-aware variants train with (shape-colour featuriser), with its
# diagnostics against the ground truth (last line JSON); every seed uses it
job graph $V/cadon-viz graph "$DATA" --out "$OUT/graph/graph.npz" --max-frames 50 --seed 0 --quiet
job benchmark $V/cadon-viz benchmark "$DATA" --out results/cb/keypoints.json --frames-per-scene 4
# the labelled benchmark's dataset (labelling/cb320 was made on it with cadon-label)
job generate-cb320 $V/cadon-viz generate --out data/cb320 --preset cans-books --seed 0 \
  --width 320 --height 240

export recipe="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --no-progress \
  --checkpoint-every 250 --keep-checkpoints 8 --iterations 1000 --network.descriptor-dim 16"
runs() { [ "$1" = 0 ] && echo runs/cb || echo "runs/cb_seed$1"; }
train() {  # train SEED VARIANT: runs/<seed folder>/<variant>-d16
  job "train-$2-seed$1" $V/cadon-viz train "$DATA" --variant "$2" --out "$(runs "$1")/$2-d16" \
    $recipe --seed "$1" --graph "$OUT/graph/graph.npz"
}
export -f runs train
# DON, DON+Soft, DON+GT and DON+Soft+GT at seeds 0-2; a fourth seed of DON, DON+Soft and
# DON+Soft+GT, whose spread over seeds 0-2 was widest. DON+Hard: its classes are the
# categories' partition at every seed, so its sampler draws what DON+GT's does (it only asks
# whether two sequences' classes differ); trained at seed 0, where its weights are checked to
# be DON+GT's, and taken as DON+GT's at seeds 1 and 2. The triplet variants (three images a
# step) go first.
trainings=()
for v in don-soft don-soft-gt; do for seed in 0 1 2 3; do trainings+=("train $seed $v"); done; done
for seed in 0 1 2 3; do trainings+=("train $seed don"); done
for seed in 0 1 2; do trainings+=("train $seed don-gt"); done
trainings+=("train 0 don-hard")
pool "${trainings[@]}"
echo "trainings done after $(( $(date +%s) - start )) s"

methods=(don don-soft don-gt don-soft-gt)
models() { for m in "${methods[@]}"; do echo "$(runs "$1")/$m-d16"; done; }
seed0="$(models 0 | tr '\n' ' ') runs/cb/don-hard-d16"
seed3="runs/cb_seed3/don-d16 runs/cb_seed3/don-soft-d16 runs/cb_seed3/don-soft-gt-d16"
correspondence() {  # correspondence NAME OUTDIR MODELS... [--daisy]
  job "$1" $V/cadon-viz eval correspondence --benchmark results/cb/keypoints.json \
    --reference don-d16 --out "$2" --models "${@:3}"
}
export -f correspondence
evaluations=(
  # the labelled benchmark (labelling/cb320, made with cadon-label), its dataset made above
  "job labelled $V/cadon-viz eval correspondence --benchmark labelling/cb320/keypoints.json \
    --models runs/cb/don-d16 runs/cb/don-soft-d16 runs/cb/don-gt-d16 runs/cb/don-soft-gt-d16 \
    --reference don-d16 --max-pairs 1000 --out $OUT/labelled_cb320"
  "correspondence correspondence-seed0 $OUT/correspondence $seed0 --daisy"
  # where a click on a held-out object lands in the clutter scenes (ground truth to report only)
  "job landing $V/cadon-viz eval landing $DATA --models $seed0 --daisy --reference don-d16 \
    --out $OUT/landing"
  "job tsne $V/cadon-viz eval tsne $DATA --models runs/cb/don-d16 runs/cb/don-gt-d16 \
    runs/cb/don-soft-d16 runs/cb/don-soft-gt-d16 --out $OUT/tsne"
  "correspondence correspondence-seed1 $OUT/seed1/correspondence $(models 1 | tr '\n' ' ')"
  "correspondence correspondence-seed2 $OUT/seed2/correspondence $(models 2 | tr '\n' ' ')"
  "correspondence correspondence-seed3 $OUT/seed3/correspondence $seed3"
  "job hard-partition $V/python scripts/hard_partition.py $DATA --graph $OUT/graph/graph.npz \
    --seeds 0 1 2 --compare runs/cb/don-hard-d16 runs/cb/don-gt-d16"
)
pool "${evaluations[@]}"
cp "$LOGS/hard-partition.log" "$OUT/hard_partition.txt"
job seed-table $V/python scripts/seed_table.py --out "$OUT/seeds" "$OUT/correspondence" \
  "$OUT/seed1/correspondence" "$OUT/seed2/correspondence" "$OUT/seed3/correspondence"

cp docs/results/cans-books/notes.md "$OUT/notes.md"
job report $V/cadon-viz report --results "$OUT" --out docs/results/report.md \
  --title "cans-books at CPU scale"
cp "$OUT/correspondence/metrics.json" docs/results/cans-books/metrics.json
for seed in 1 2 3; do
  cp "$OUT/seed$seed/correspondence/metrics.json" "docs/results/cans-books/metrics_seed$seed.json"
done
cp "$OUT/seeds/seeds.json" docs/results/cans-books/seeds.json
cp "$OUT/landing/landing.json" docs/results/cans-books/landing.json
cp "$OUT/hard_partition.txt" docs/results/cans-books/hard_partition.txt
cp "$OUT/labelled_cb320/metrics.json" docs/results/cans-books/metrics_labelled_cb320.json
echo "protocol (the report) took $(( $(date +%s) - start )) s"
[ "${SKIP_RECIPE:-0}" = 1 ] || scripts/recipe_cans_books.sh
