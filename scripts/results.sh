#!/usr/bin/env bash
# The README's results table: for every task, $DEMOS expert demos (seeds 11..), 5 held-out demos
# for the validation loss (seeds 43000..), and `bimanual ablate` with the same budget for each
# setting and each training seed in $SEEDS: no attention, the ORACLE saliency and the RANDOM-INIT
# DINOv2 control (1 head); then the open_jar head ablation (0, 1, 3, 5 heads). Checkpoints are
# selected on 10 validation episodes (seed 43) and tested on 25 per test seed ($TEST_SEEDS). The
# exports go to results/$CONFIG/$DEMOS/TASK/SETTING/seedK (the layout `bimanual results` reads),
# and the tables are regenerated at the end.
#
#   bash scripts/results.sh            # all four tasks, every setting, then the open_jar head ablation
#   TASKS="open_drawer" bash scripts/results.sh
#   CONTROL_TASKS="open_drawer" bash scripts/results.sh   # the random-init control on these tasks only (empty: none)
#   ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh   # no attention only (the README's rows)
#   SEEDS="0 1 2" DEMOS=100 bash scripts/results.sh
#   EXTRA="--label-pose commanded" OUT=runs/exp/labels WORK=runs/exp/labels-work bash scripts/results.sh
#                                      # an experiment: more training switches, outside results/
#   CONFIG=cpu-encoded bash scripts/results.sh   # records its demos with `bimanual encoded-demos`
#
# Budget on a 2-core machine, per setting and training seed: training (1,000 steps, both roles;
# docs/benchmarks.md has the rate per config) and ~2.5 s per evaluation episode on 2 workers (up to
# 8 checkpoint pairs x 10 validation episodes, 25 test episodes per test seed).
# Everything is resumable: a finished setting is reused, also from results/ alone (a fresh clone).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
TASKS=${TASKS:-"open_drawer open_jar put_item_in_drawer hand_over_item"}
STEPS=${STEPS:-1000}
CONFIG=${CONFIG:-cpu}
DEMOS=${DEMOS:-10}
SEEDS=${SEEDS:-0}
TEST_SEEDS=${TEST_SEEDS:-"88 89 90 91"}
OUT=${OUT:-results/$CONFIG/$DEMOS}
WORK=${WORK:-runs/results/$CONFIG/$DEMOS}
read -r -a EXTRA_ARGS <<< "${EXTRA:-}"
ORACLE_ARGS=(--saliency oracle)
if [ "${ORACLE:-1}" = 0 ]; then ORACLE_ARGS=(); fi
# A config that trains on demos through the action encoding (TrainConfig.demo_expert) gets them
# from `bimanual encoded-demos`, in files of their own; DATA_EXPERT=encoded-50 gives any config those.
EXPERT=${DATA_EXPERT:-$("$PY" -c "from bimanual_policies.config import get_config; print(get_config('$CONFIG').demo_expert or '')")}
RECORD=(demos)
SUFFIX=""
if [ -n "$EXPERT" ]; then RECORD=(encoded-demos); SUFFIX="_${EXPERT}"; fi
mkdir -p data
for t in $TASKS; do
  data="data/${t}_${DEMOS}${SUFFIX}.h5" val="data/${t}_val5${SUFFIX}.h5"
  [ -f "$data" ] || "$PY" -m bimanual.cli "${RECORD[@]}" --task "$t" --episodes "$DEMOS" --seed 11 --out "$data" --no-progress
  [ -f "$val" ] || "$PY" -m bimanual.cli "${RECORD[@]}" --task "$t" --episodes 5 --seed 43000 --out "$val" --no-progress
  heads=(0)
  case " ${CONTROL_TASKS-$TASKS} " in *" $t "*) heads=(0 1) ;; esac  # with the random-init control
  for seed in $SEEDS; do
    "$PY" -m bimanual.cli ablate --task "$t" --data "$data" --val-data "$val" \
      --heads "${heads[@]}" --dinov2 random-init "${ORACLE_ARGS[@]}" --config "$CONFIG" --steps "$STEPS" \
      --checkpoint-every $((STEPS / 4)) --val-every $((STEPS / 4)) --seed "$seed" --val-episodes 10 \
      --episodes 25 --test-seeds $TEST_SEEDS --workers 2 --work "$WORK" --out "$OUT" --no-progress "${EXTRA_ARGS[@]}"
  done
done
if [ "${ABLATION:-1}" = 1 ]; then
  t=open_jar
  "$PY" -m bimanual.cli ablate --task "$t" --data "data/${t}_${DEMOS}${SUFFIX}.h5" --val-data "data/${t}_val5${SUFFIX}.h5" \
    --heads 0 1 3 5 --dinov2 random-init "${ORACLE_ARGS[@]}" --config "$CONFIG" --steps "$STEPS" \
    --checkpoint-every $((STEPS / 4)) --val-every $((STEPS / 4)) --seed 0 --val-episodes 10 \
    --episodes 25 --test-seeds $TEST_SEEDS --workers 2 --work "runs/results/$CONFIG/$DEMOS" --out "$OUT" --no-progress
fi
"$PY" -m bimanual.cli results   # the README's table and docs/results.md's, from results/
