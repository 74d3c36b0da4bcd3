#!/usr/bin/env bash
# Session 2026-12-24 (sixth), after s8_queue3's offset-head cells (seeds 0-2, left running when that
# queue was stopped): 10 validation episodes per seed decide little (7 vs 8 of 10 at seeds 0 and 1,
# while the tests read 36 vs 46 and 62 vs 34), so both configs' chosen checkpoints also play 50
# validation episodes of seed 43 (the first 10 are the selection's); then commanded labels alone.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s8/policies
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for k in 0 1 2; do
  for pair in "base results/cpu-arrivals-arm-ema/10/open_drawer/none/seed$k" \
              "offset-local-commanded runs/exp/s8/offset-local-commanded/10/open_drawer/none/seed$k"; do
    set -- $pair
    .venv/bin/python -m bimanual.cli eval --run "$2" --task open_drawer --seed 43 --episodes 50 --workers 2 \
      --out "runs/exp/s8/val50/$1/seed$k" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
  done
done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--label-pose commanded" OUT=runs/exp/s8/commanded/10 WORK=runs/exp/s8/commanded-work/10
