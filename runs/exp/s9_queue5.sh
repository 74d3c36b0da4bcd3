#!/usr/bin/env bash
# Session 2026-12-24 (seventh): what s9_queue3/4 lost at 20:41 (reinstalling the policies package
# registered the new `ensemble` entry point, which the worktree's older code lacked, so every CLI
# call there failed): staymap2's 50 validation episodes, the EMA cell and its validation, and
# put_item_in_drawer at 100 demos, training seeds 1 and 2. The worktree is now at 5abf582.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s9b/policies
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
val() {
  .venv/bin/python -m bimanual.cli eval --run "$1" --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 \
    --out "$2" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
}
val runs/exp/s9/staymap2/put_item_in_drawer/none/seed0 runs/exp/s9/val50/staymap2/seed0
export ABLATION=0 ORACLE=0 CONTROL_TASKS= CONFIG=cpu-encoded TASKS=put_item_in_drawer
run SEEDS=0 EXTRA="--ema 0.99" OUT=runs/exp/s9/ema WORK=runs/exp/s9/ema-work
val runs/exp/s9/ema/put_item_in_drawer/none/seed0 runs/exp/s9/val50/ema/seed0
echo "=== $(date -u +%H:%M:%S) validation done"
run SEEDS="1 2" DEMOS=100
