#!/usr/bin/env bash
# Part 2 of the cans-books protocol (scripts/protocol_cans_books.sh runs it after part 1): the
# measurements the recipe was chosen from, at D = 5 unless said. The five methods at seed 0 and
# the ablation of the cross-sequence term (their report: docs/results/cans-books/d5/report.md),
# DON and DON+Soft at seeds 1 and 2, quality against steps, the cross-hinge normalisation,
# D = 16 against D = 5, the descriptor spread. About 4 hours on 2 idle cores (twenty-one
# trainings of 1,000 or 2,000 steps, two at a time); prints the time it took.
#
#   scripts/recipe_cans_books.sh               # SEED=0 ITERATIONS=1000
set -euo pipefail
cd "$(dirname "$0")/.."
V=${VENV:-.venv}/bin
DATA=${DATA:-/tmp/cb}
RUNS=${RUNS:-runs/cb}
RESULTS=${RESULTS:-results/cb}
D5=${D5:-results/cb_d5}  # the D = 5 report's folders
SEED=${SEED:-0}
ITERATIONS=${ITERATIONS:-1000}
start=$(date +%s)

$V/cadon-viz generate --out "$DATA" --preset cans-books --seed 0 --width 160 --height 120
# the graph the class-aware variants build (default shape-colour featuriser), with its
# diagnostics against the ground truth (last line JSON)
$V/cadon-viz graph "$DATA" --out "$D5/graph/graph.npz" --max-frames 50 --seed "$SEED" --quiet

recipe="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --no-progress \
  --checkpoint-every 250 --iterations $ITERATIONS"
common="$recipe --seed $SEED"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}  # two trainings side by side, one core each
train() { $V/cadon-viz train "$DATA" --variant "$1" --out "$RUNS/$2" $common "${@:3}"; }
# the five methods ...
(train don don; train don-soft-gt don-soft-gt; train don-gt don-gt) &
(train don-soft don-soft; train don-hard don-hard) &
wait
# ... and the single-object ablation of the cross-sequence term (DON+Soft+GT: the same
# negatives as the paper's sanity check): its weight, no term at all, and the negatives in a
# forward pass of their own (BatchNorm statistics of the anchor pair as in DON)
(train don-soft-gt don-soft-gt-w025 --class-aware.soft-weight 0.25;
 train don-soft-gt don-soft-gt-w0 --class-aware.soft-weight 0) &
(train don-soft-gt don-soft-gt-sep --class-aware.separate-negatives) &
wait

$V/cadon-viz benchmark "$DATA" --out "$RESULTS/keypoints.json" --frames-per-scene 4
models=("$RUNS/don" "$RUNS/don-hard" "$RUNS/don-soft" "$RUNS/don-gt" "$RUNS/don-soft-gt"
  "$RUNS/don-soft-gt-w025" "$RUNS/don-soft-gt-w0" "$RUNS/don-soft-gt-sep")
$V/cadon-viz eval correspondence --benchmark "$RESULTS/keypoints.json" --models "${models[@]}" \
  --daisy --reference don --out "$D5/correspondence"
# the labelled benchmark (labelling/cb320, made with cadon-label; its dataset recreated here)
$V/cadon-viz generate --out data/cb320 --preset cans-books --seed 0 --width 320 --height 240
$V/cadon-viz eval correspondence --benchmark labelling/cb320/keypoints.json \
  --models "$RUNS/don" "$RUNS/don-soft" "$RUNS/don-soft-gt" --daisy --reference don \
  --max-pairs 1000 --out "$D5/labelled_cb320"
$V/cadon-viz eval classify "$DATA" --weights "$RUNS/don" --out "$D5/classify"
$V/cadon-viz eval tsne "$DATA" --models "$RUNS/don" "$RUNS/don-gt" "$RUNS/don-hard" \
  "$RUNS/don-soft" --out "$D5/tsne"
# DON and DON+Soft at two more training seeds, scored on the same pairs: the spread over seeds
for seed in 1 2; do
  (common="$recipe --seed $seed"; train don "../cb_seed$seed/don") &
  (common="$recipe --seed $seed"; train don-soft "../cb_seed$seed/don-soft") &
  wait
  $V/cadon-viz eval correspondence --benchmark "$RESULTS/keypoints.json" \
    --models "runs/cb_seed$seed/don" "runs/cb_seed$seed/don-soft" --reference don \
    --out "results/cb_seed$seed/correspondence"
done
$V/python scripts/seed_table.py "$D5/correspondence" results/cb_seed1/correspondence \
  results/cb_seed2/correspondence > docs/results/cans-books/d5/seeds.md

# quality against steps: DON and DON+Soft to 2,000 steps, every 250-step checkpoint kept and
# scored on the same pairs (docs/results/cans-books/curve.md)
curve="$recipe --seed $SEED --iterations 2000 --keep-checkpoints 8"  # the later --iterations wins
(common="$curve"; train don ../cb_curve/don) &
(common="$curve"; train don-soft ../cb_curve/don-soft) &
wait
$V/python scripts/steps_curve.py --benchmark "$RESULTS/keypoints.json" --runs runs/cb_curve/don \
  runs/cb_curve/don-soft --steps 250 500 1000 1500 2000 --out "$RESULTS/curve"
# the cross hinge divided by all its pairs instead of the hard ones (1,000 steps)
train don-soft don-soft-all --class-aware.soft-normalise all --keep-checkpoints 8
$V/python scripts/steps_curve.py --benchmark "$RESULTS/keypoints.json" --runs runs/cb_curve/don \
  runs/cb_curve/don-soft "$RUNS/don-soft-all" --steps 1000 --out "$RESULTS/fix_all"
# D = 16: DON and DON+Soft at three seeds, paired on the same pairs (docs/results/cans-books/d16.md);
# the runs are part 1's (scripts/protocol_cans_books.sh)
d16runs() { [ "$1" = 0 ] && echo runs/cb || echo "runs/cb_seed$1"; }
for seed in 0 1 2; do
  $V/python scripts/steps_curve.py --benchmark "$RESULTS/keypoints.json" \
    --runs "$(d16runs $seed)/don-d16" "$(d16runs $seed)/don-soft-d16" --steps 1000 \
    --out "results/cb_d16_seed$seed"
done
# seed 0 against steps beside D = 5 (d16.md's curve table)
$V/python scripts/steps_curve.py --benchmark "$RESULTS/keypoints.json" \
  --runs runs/cb/don-d16 runs/cb/don-soft-d16 runs/cb_curve/don runs/cb_curve/don-soft \
  --steps 250 500 1000 --out "$RESULTS/d16"
$V/python scripts/seed_table.py results/cb_d16_seed{0,1,2}/step_001000 \
  > docs/results/cans-books/d16_seeds.md
$V/python scripts/descriptor_spread.py "$DATA" --models runs/cb_curve/don/checkpoints/step_001000 \
  runs/cb_curve/don-soft/checkpoints/step_001000 runs/cb/don-d16 runs/cb/don-soft-d16 \
  > "$RESULTS/descriptor_spread.md"
# backbone and resolution beside the recipe (DON, D = 16, seed 0): ResNet-34 at 160x120, paired
# with part 1's ResNet-18 on the same pairs, and ResNet-18 at 320x240 on data/cb320's own
# benchmark (other pairs: compared unpaired)
d16="$recipe --seed 0 --network.descriptor-dim 16 --keep-checkpoints 8"
($V/cadon-viz train "$DATA" --variant don --out runs/cb/don-r34-d16 $d16 \
  --network.backbone resnet34) &
($V/cadon-viz generate --out data/cb320 --preset cans-books --seed 0 --width 320 --height 240
 $V/cadon-viz train data/cb320 --variant don --out runs/cb320/don-d16 $d16 --iterations 500) &
wait
$V/python scripts/steps_curve.py --benchmark "$RESULTS/keypoints.json" \
  --runs runs/cb/don-d16 runs/cb/don-r34-d16 --steps 500 1000 --out results/cb_backbone
$V/cadon-viz benchmark data/cb320 --out results/cb320/keypoints.json --frames-per-scene 4
$V/python scripts/steps_curve.py --benchmark results/cb320/keypoints.json \
  --runs runs/cb320/don-d16 --steps 250 500 --out results/cb320/curve
cp "$RESULTS/curve/curve.md" docs/results/cans-books/curve.md
cp "$RESULTS/curve/curve.png" docs/results/cans-books/curve.png
cp docs/results/cans-books/d5/notes.md "$D5/notes.md"
$V/cadon-viz report --results "$D5" --out docs/results/cans-books/d5/report.md \
  --title "cans-books at CPU scale, D = 5 (how the recipe was chosen)"
cp "$D5/correspondence/metrics.json" docs/results/cans-books/d5/metrics.json
cp "$D5/labelled_cb320/metrics.json" docs/results/cans-books/d5/metrics_labelled_cb320.json
cp "$D5/classify/metrics.json" docs/results/cans-books/d5/classify_metrics.json
echo "recipe measurements took $(( $(date +%s) - start )) s"
