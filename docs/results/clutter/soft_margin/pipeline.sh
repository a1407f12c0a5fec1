#!/usr/bin/env bash
# DON+Soft, the clutter recipe at 160x120 for 4,000 steps (clutter.md item 4) with the
# c-weighted terms at margin M (--class-aware.soft-margin), then evaluated beside the same
# seed's DON+Soft at the run's margin (0.5): same clicks and pairs, clutter frames at 2x,
# the object context (W 4, r 0.0175); args: set(cb320|ycb320) seed margin
set -euo pipefail
cd /work/wt_s22
export PYTHONPATH=/work/wt_s22 OMP_NUM_THREADS=1
CV=/work/main/.venv/bin/cadon-viz
s=$1; S=$2; M=$3
source scripts/clutter_recipe.sh
R="--lr 1e-3 --network.backbone resnet18 --network.no-imagenet --checkpoint-every 1000 \
   --keep-checkpoints 8 --iterations 4000 --network.descriptor-dim 16 --seed $S $CLUTTER_RECIPE"
run=runs/$s/seed$S/don-soft-sm$M-clutter-160-4k-d16
nice $CV train /tmp/$s --variant don-soft --graph /work/wt_s18/results/$s/graph/graph.npz \
    --out $run $R --height 120 --width 160 --class-aware.soft-margin $M --no-progress
echo TRAIN_DONE $(date)
name=$([ $s = cb320 ] && echo cans-books || echo ycb)
ck=runs/ck/$name/seed$S/don-soft; mkdir -p $ck
for e in json safetensors; do
  ln -sf /work/wt_s19/runs/ck/$name/seed$S/don-soft/dilated-160-4000.$e $ck/dilated-160-4000.$e
  ln -sf /work/wt_s22/$run/model.$e $ck/sm$M-160-4000.$e
done
Ms="$ck/dilated-160-4000.safetensors $ck/sm$M-160-4000.safetensors"
O="--clutter-scales 2 --object-context 4 --context-radius 0.0175 --reference don-soft:dilated-160-4000@clutter2+context"
out=results/soft_margin/$name/seed$S
nice $CV eval landing /tmp/$s $O --training-sequences 0 --models $Ms --out $out/landing
echo LANDING_DONE $(date)
nice $CV eval correspondence --benchmark /work/wt_s18/results/$s/keypoints.json $O --models $Ms --out $out/correspondence
echo EVAL_DONE $(date)
