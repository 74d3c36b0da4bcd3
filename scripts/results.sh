#!/usr/bin/env bash
# The README's results table: for every task, 10 expert demos (seeds 11..), 5 held-out demos for
# the validation loss (seeds 43000..), and `bimanual ablate` with the same budget and seeds for
# each setting: no attention, the ORACLE saliency and the RANDOM-INIT DINOv2 control (1 head);
# then the open_jar head ablation (0, 1, 3, 5 heads). Checkpoints are selected on 10 validation
# episodes (seed 43) and tested on 25 (seed 88). Exported runs, tables and plots go to $OUT.
#
#   bash scripts/results.sh            # all four tasks, every setting, then the open_jar head ablation
#   TASKS="open_drawer" bash scripts/results.sh
#   CONTROL_TASKS="open_drawer" bash scripts/results.sh   # the random-init control on these tasks only (empty: none)
#   ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh   # no attention only (the README's rows)
#
# Budget on a 2-core machine, per setting: ~11 min of training (1,000 steps of the U-Net `cpu`
# config, both roles) and ~10 min of evaluation (8 checkpoint pairs x 10 validation episodes, 25
# test episodes) on a Xeon with AMX; ~27-35 min per setting on a 2-core AMD EPYC with AVX2 only
# (~17 min of training, ~10-15 of evaluation; a random-init DINOv2 setting's evaluation is slower).
# Everything is resumable: a finished setting is reused, also from $OUT alone (a clone with results/).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
TASKS=${TASKS:-"open_drawer open_jar put_item_in_drawer hand_over_item"}
STEPS=${STEPS:-1000}
OUT=${OUT:-results/unet}
ORACLE_ARGS=(--saliency oracle)
if [ "${ORACLE:-1}" = 0 ]; then ORACLE_ARGS=(); fi
COMMON=(--config cpu --steps "$STEPS" --checkpoint-every $((STEPS / 4)) --val-every $((STEPS / 4)) --seed 0
        --val-episodes 10 --episodes 25 --workers 2 --work "runs/$(basename "$OUT")" --out "$OUT" --no-progress)
mkdir -p data
for t in $TASKS; do
  [ -f "data/${t}_10.h5" ] || "$PY" -m bimanual.cli demos --task "$t" --episodes 10 --seed 11 --out "data/${t}_10.h5" --no-progress
  [ -f "data/${t}_val5.h5" ] || "$PY" -m bimanual.cli demos --task "$t" --episodes 5 --seed 43000 --out "data/${t}_val5.h5" --no-progress
  heads=(0)
  case " ${CONTROL_TASKS-$TASKS} " in *" $t "*) heads=(0 1) ;; esac  # with the random-init control
  "$PY" -m bimanual.cli ablate --task "$t" --data "data/${t}_10.h5" --val-data "data/${t}_val5.h5" \
    --heads "${heads[@]}" --dinov2 random-init "${ORACLE_ARGS[@]}" "${COMMON[@]}"
done
if [ "${ABLATION:-1}" = 1 ]; then
  t=open_jar
  "$PY" -m bimanual.cli ablate --task "$t" --data "data/${t}_10.h5" --val-data "data/${t}_val5.h5" \
    --heads 0 1 3 5 --dinov2 random-init "${ORACLE_ARGS[@]}" "${COMMON[@]}"
fi
"$PY" -m bimanual_policies.ablate "$OUT"   # $OUT/table.md: every task beside the seed paper
