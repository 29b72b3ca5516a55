#!/usr/bin/env bash
# The long runs recorded in BENCHMARKS.md (scene v2). Resumable: run again to continue, raise the
# budgets (PRIOR_STEPS, FIG5_STEPS, TOMATO_STEPS, GLOVE_STEPS) to extend. Writes runs/long/.
set -euo pipefail
cd "$(dirname "$0")/../.."
B=.venv/bin/exoglove
DATA=${DATA:-../shared/data/dexycb-subject01}
R=runs/long/references
HELD_OUT=$R/006_mustard_bottle-20200709_143257.npz
TOMATO=$R/005_tomato_soup_can-20200709_142853.npz
LR=3e-4
if [ ! -f "$TOMATO" ]; then
  $B reference import $(ls "$DATA"/ycb-00{2,4,5,6,7,8}_*.npz) --out $R --json
fi
mkdir -p runs/long/prior-references
for f in $R/*.npz; do [ "$f" = "$HELD_OUT" ] || ln -sf "../references/$(basename "$f")" runs/long/prior-references/; done
$B train prior --references runs/long/prior-references --steps ${PRIOR_STEPS:-300000} --out runs/long/prior \
   --learning-rate $LR --eval-every 50000 --eval-trials 4 --resume
for variant in with-prior scratch; do
  init=(); [ $variant = with-prior ] && init=(--init-from runs/long/prior)
  $B train manipulation --references $HELD_OUT "${init[@]}" --steps ${FIG5_STEPS:-60000} \
     --out runs/long/fig5-$variant --learning-rate $LR --eval-every 10000 --eval-trials 3 --resume
done
$B train manipulation --references $TOMATO --init-from runs/long/prior --steps ${TOMATO_STEPS:-1250000} \
   --out runs/long/tomato --learning-rate $LR --eval-every 50000 --eval-trials 5 --resume
$B evaluate runs/long/tomato --trials 30 --json
$B train glove --hand runs/long/tomato --impairment sarcopenia --steps ${GLOVE_STEPS:-150000} \
   --out runs/long/tomato-glove --learning-rate $LR --eval-every 25000 --eval-trials 3 --resume
$B evaluate runs/long/tomato-glove --conditions healthy,impaired,assisted --trials 30 --json
