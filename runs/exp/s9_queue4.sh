#!/usr/bin/env bash
# Session 2026-12-24 (seventh), after s9_queue3: put_item_in_drawer, 10 demos, cpu-encoded with the
# weights' moving average (--ema 0.99, what lifted open_drawer 97 -> 123 of 300), training seed 0,
# and its chosen checkpoints on 50 validation episodes; then put_item_in_drawer at 100 demos,
# training seeds 1 and 2 (cpu-encoded), for the 3-seed 100-demo cell.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s9b/policies
while pgrep -f "s9_queue[123][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS= CONFIG=cpu-encoded TASKS=put_item_in_drawer
run SEEDS=0 EXTRA="--ema 0.99" OUT=runs/exp/s9/ema WORK=runs/exp/s9/ema-work
.venv/bin/python -m bimanual.cli eval --run runs/exp/s9/ema/put_item_in_drawer/none/seed0 --task put_item_in_drawer \
  --seed 43 --episodes 50 --workers 2 --out runs/exp/s9/val50/ema/seed0 --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
echo "=== $(date -u +%H:%M:%S) validation done"
run SEEDS="1 2" DEMOS=100
