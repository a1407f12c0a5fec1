#!/usr/bin/env bash
# The clutter recipe against the paper's training, on one object set, scaled to 2 CPU cores:
# DON as the paper trains it (single-object pairs), DON with the clutter recipe, and DON+Soft
# with the same clutter recipe, at SEEDS; the correspondence benchmark per seed (paired against
# DON with the clutter recipe), the seed table and where clicks land (per seed).
#
#   scripts/clutter_protocol.sh                                  # cans-books, seeds 0 1 2
#   SET=ycb scripts/clutter_protocol.sh                          # the YCB preset of the scans
#   PRESET=... DATA=/tmp/x OUT=results/clutter_x scripts/clutter_protocol.sh
#
# The recipe is that of docs/results/clutter.md (*Object scale*, item 4, and the object
# context): the set rendered at WIDTH x HEIGHT (320x240), trained at TRAIN_WIDTH x
# TRAIN_HEIGHT (160x120) for ITERATIONS (4,000) steps, checkpoints every CHECKPOINT_EVERY
# (1,000). The clutter recipe (CLUTTER, scripts/clutter_recipe.sh): half of the pairs
# synthetic multi-object pairs (one or two objects of other training sequences pasted over
# both images, see cadon_viz/train/clutter.py) and a background margin of 2.0, as Dense
# Object Nets' multi-object configurations.
# SET: cans-books (the preset) or ycb (the cans-books preset's layout over the scans of
# MESHES, ../shared/meshes/ycb, with CATEGORIES, scripts/ycb_categories.yaml); DATA, OUT,
# BENCH, GRAPH, RUNS and LOGS default to folders named after it.
# BASELINE_SEEDS: the seeds DON is trained at without clutter (default: all of SEEDS; " " for
# none). SKIP_TRAIN=1 evaluates the runs already under RUNS.
# CLUTTER_SCALE (2): the evaluations describe the clutter scenes' frames at this multiple of
# the training size as well (--clutter-scales; the objects there look half as large as in the
# captures, docs/results/clutter.md, *Object scale*), each model again as NAME@clutterK paired
# with itself, and the reference is DON with the clutter recipe at that scale; 1: as trained.
# OBJECT_CONTEXT (4): every model (and scale) again as NAME+context, its clutter matches
# searched with the object context at that weight and its default window (r = 0.0175),
# paired with its plain search (docs/results/clutter.md, *Query-time object context*); 0: not.
# The reference is then DON with the clutter recipe at the scale and with the context.
# Trainings, then evaluations, run LANES (2) at a time with one thread each; each job's output
# is under $LOGS and its time is printed as it ends.
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
SET=${SET:-cans-books}
case "$SET" in
  cans-books) short=cb set_args=() ;;
  ycb) short=ycb set_args=(--meshes "${MESHES:-../shared/meshes/ycb}"
                           --categories "${CATEGORIES:-scripts/ycb_categories.yaml}") ;;
  *) echo "ERROR SET=$SET: expected cans-books or ycb" >&2; exit 2 ;;
esac
PRESET=${PRESET:-cans-books}
WIDTH=${WIDTH:-320} HEIGHT=${HEIGHT:-240}
TRAIN_WIDTH=${TRAIN_WIDTH-160} TRAIN_HEIGHT=${TRAIN_HEIGHT-120}  # set empty: the render's size
ITERATIONS=${ITERATIONS:-4000} CHECKPOINT_EVERY=${CHECKPOINT_EVERY:-1000}
DATA=${DATA:-/tmp/$short$WIDTH}
OUT=${OUT:-results/clutter_$short$WIDTH}
BENCH=${BENCH:-results/$short$WIDTH/keypoints.json}
GRAPH=${GRAPH:-results/$short$WIDTH/graph/graph.npz}
RUNS=${RUNS:-runs/clutter_$short$WIDTH}
LOGS=${LOGS:-runs/logs/clutter_$short$WIDTH}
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
if [ "$OBJECT_CONTEXT" != 0 ]; then reference+="+context"; fi
start=$(date +%s)
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
export V DATA OUT BENCH GRAPH RUNS LOGS CLUTTER
mkdir -p "$LOGS"

source scripts/jobs.sh  # job NAME COMMAND..., pool LINE...

[ -d "$DATA" ] || job generate $V/cadon-viz generate --out "$DATA" --preset "$PRESET" \
  "${set_args[@]}" --seed 0 --width "$WIDTH" --height "$HEIGHT" --workers 1
[ -f "$GRAPH" ] || job graph $V/cadon-viz graph "$DATA" --out "$GRAPH" --max-frames 50 \
  --seed 0 --quiet
[ -f "$BENCH" ] || job benchmark $V/cadon-viz benchmark "$DATA" --out "$BENCH" \
  --frames-per-scene 4

export recipe="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --no-progress \
  --checkpoint-every $CHECKPOINT_EVERY --keep-checkpoints 8 --iterations $ITERATIONS \
  --network.descriptor-dim 16${TRAIN_HEIGHT:+ --height $TRAIN_HEIGHT}\
${TRAIN_WIDTH:+ --width $TRAIN_WIDTH}"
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
