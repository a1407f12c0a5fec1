#!/usr/bin/env bash
# The clutter recipe against the paper's training, on one object set, scaled to 2 CPU cores:
# DON as the paper trains it (single-object pairs), DON with the clutter recipe, and DON+Soft
# with the same clutter recipe, at SEEDS; the correspondence benchmark per seed (paired against
# DON with the clutter recipe), the seed table and where clicks land (per seed).
#
#   scripts/clutter_protocol.sh                                  # cans-books, seeds 0 1 2
#   PRESET=... DATA=/tmp/x OUT=results/clutter_x scripts/clutter_protocol.sh
#
# The clutter recipe (CLUTTER): half of the pairs synthetic multi-object pairs (one or two
# objects of other training sequences pasted over both images, see cadon_viz/train/clutter.py)
# and a background margin of 2.0, as Dense Object Nets' multi-object configurations.
# BASELINE_SEEDS: the seeds DON is trained at without clutter (default: all of SEEDS; " " for
# none). SKIP_TRAIN=1 evaluates the runs already under RUNS.
# CLUTTER_SCALE (2): the evaluations describe the clutter scenes' frames at this multiple of
# the training size as well (--clutter-scales; the objects there look half as large as in the
# captures, docs/results/clutter.md, *Object scale*), each model again as NAME@clutterK paired
# with itself, and the reference is DON with the clutter recipe at that scale; 1: as trained.
# OBJECT_CONTEXT (4): every model (and scale) again as NAME+context, its clutter matches
# searched with the object context at that weight, paired with its plain search
# (docs/results/clutter.md, *Query-time object context*); 0: not.
# Trainings, then evaluations, run LANES (2) at a time with one thread each; each job's output
# is under $LOGS and its time is printed as it ends.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
PRESET=${PRESET:-cans-books}
DATA=${DATA:-/tmp/cb}
OUT=${OUT:-results/clutter_cb}
BENCH=${BENCH:-results/cb/keypoints.json}
GRAPH=${GRAPH:-results/cb16/graph/graph.npz}
RUNS=${RUNS:-runs/clutter_cb}
LOGS=${LOGS:-runs/logs/clutter_cb}
LANES=${LANES:-2}
SEEDS=${SEEDS:-"0 1 2"}
BASELINE_SEEDS=${BASELINE_SEEDS:-$SEEDS}
source scripts/clutter_recipe.sh
CLUTTER=${CLUTTER:-$CLUTTER_RECIPE}
CLUTTER_SCALE=${CLUTTER_SCALE:-2}
OBJECT_CONTEXT=${OBJECT_CONTEXT:-4}
scale_args="--object-context $OBJECT_CONTEXT" reference=don-clutter-d16
if [ "$CLUTTER_SCALE" != 1 ]; then
  scale_args+=" --clutter-scales $CLUTTER_SCALE" reference="don-clutter-d16@clutter$CLUTTER_SCALE"
fi
start=$(date +%s)
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
export V DATA OUT BENCH GRAPH RUNS LOGS CLUTTER
mkdir -p "$LOGS"

source scripts/jobs.sh  # job NAME COMMAND..., pool LINE...

[ -d "$DATA" ] || job generate $V/cadon-viz generate \
  --out "$DATA" --preset "$PRESET" --seed 0 --width 160 --height 120
[ -f "$GRAPH" ] || job graph $V/cadon-viz graph "$DATA" --out "$GRAPH" --max-frames 50 \
  --seed 0 --quiet
[ -f "$BENCH" ] || job benchmark $V/cadon-viz benchmark "$DATA" --out "$BENCH" \
  --frames-per-scene 4

export recipe="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --no-progress \
  --checkpoint-every 250 --keep-checkpoints 8 --iterations 1000 --network.descriptor-dim 16"
train() {  # train SEED VARIANT NAME [CLUTTER...]: $RUNS/seedSEED/NAME
  job "train-$3-seed$1" $V/cadon-viz train "$DATA" --variant "$2" --out "$RUNS/seed$1/$3" \
    $recipe --seed "$1" --graph "$GRAPH" "${@:4}"
}
export -f train
trainings=()
for seed in $SEEDS; do
  trainings+=("train $seed don-soft don-soft-clutter-d16 $CLUTTER")
  trainings+=("train $seed don don-clutter-d16 $CLUTTER")
done
for seed in $BASELINE_SEEDS; do trainings+=("train $seed don don-d16"); done
if [ "${SKIP_TRAIN:-0}" != 1 ]; then
  pool "${trainings[@]}"
  echo "trainings done after $(( $(date +%s) - start )) s"
fi

models() {  # the models of seed $1 that exist
  for m in don-d16 don-clutter-d16 don-soft-clutter-d16; do
    [ -f "$RUNS/seed$1/$m/model.json" ] && echo "$RUNS/seed$1/$m"
  done
}
evaluations=()
for seed in $SEEDS; do
  evaluations+=("job correspondence-seed$seed $V/cadon-viz eval correspondence --benchmark \
    $BENCH --reference $reference $scale_args --out $OUT/seed$seed/correspondence \
    --models $(models "$seed" | tr '\n' ' ')")
  evaluations+=("job landing-seed$seed $V/cadon-viz eval landing $DATA --reference \
    $reference $scale_args --out $OUT/seed$seed/landing --models $(models "$seed" | tr '\n' ' ')")
done
pool "${evaluations[@]}"
folders=()
for seed in $SEEDS; do folders+=("$OUT/seed$seed/correspondence"); done
job seed-table $V/python scripts/seed_table.py --out "$OUT/seeds" "${folders[@]}"
echo "clutter protocol took $(( $(date +%s) - start )) s"
