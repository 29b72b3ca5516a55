#!/usr/bin/env bash
# The residual-control runs recorded in BENCHMARKS.md (session 4): the tomato-can manipulation policy
# as a residual on computed muscle control (positioner mount, grip contacts), then the glove on the
# sarcopenic hand with that policy frozen, each evaluated over 30 trials. Resumable: run again to
# continue; raise HAND_STEPS / GLOVE_STEPS to extend. Writes runs/long/.
set -euo pipefail
cd "$(dirname "$0")/../.."
B=.venv/bin/exoglove
DATA=${DATA:-../shared/data/dexycb-subject01}
REFS=runs/long/exec-references
TOMATO=$REFS/005_tomato_soup_can-20200709_142853.npz
if [ ! -f "$TOMATO" ]; then
  $B reference import "$DATA"/ycb-005_tomato_soup_can-20200709-subject-01-20200709_142853.npz --out $REFS --executable
fi
TASK=(--feedforward cmc --arm-offset-scale 0.02 --demo-targets reference_hand --mount positioner --contact grip)
$B train manipulation --references $TOMATO --steps ${HAND_STEPS:-300000} "${TASK[@]}" \
   --learning-rate 1e-4 --log-std-init -2.0 --eval-every 50000 --eval-trials 5 --checkpoint-every 50000 \
   --out runs/long/tomato-residual --resume
$B evaluate runs/long/tomato-residual --trials 30 --json
$B train glove --hand runs/long/tomato-residual --impairment sarcopenia --steps ${GLOVE_STEPS:-150000} \
   --learning-rate 3e-4 --eval-every 50000 --eval-trials 3 --checkpoint-every 50000 \
   --out runs/long/tomato-residual-glove --resume
$B evaluate runs/long/tomato-residual-glove --conditions healthy,impaired,assisted --trials 30 --json
