#!/usr/bin/env bash
# Session 2026-12-25 (ninth): the 100-demo cells at 4,000 steps instead of 1,000. At 100 demos
# 1,000 steps of batch 8 are ~3.3 passes over the ~2,400 acting samples (at 10 demos, 33), and
# the selection chose step 750 or 1000 in 9 of the 12 100-demo sweeps: the budget, not the data,
# may be what limits them. Checkpoints every 1,000 steps (the first is the 1,000-step run's own,
# no LR schedule), chosen on the same 10 validation episodes of seed 43, tested on seeds 88-91.
# Policies package: worktree /tmp/s11 of f679c10, so that edits in main do not reach a running job.
set -uo pipefail
cd "$(dirname "$0")/../.."
run() { echo "=== $(date -u +%H:%M:%S) $*"; env PYTHONPATH=/tmp/s11/policies "$@" ORACLE=0 CONTROL_TASKS= ABLATION=0 STEPS=4000 \
  bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading weights" | tail -12; echo "=== $(date -u +%H:%M:%S) done"; }
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS=0 OUT=runs/exp/s11/steps4000/cpu-arrivals-arm-ema/100 WORK=runs/exp/s11/work/cpu-arrivals-arm-ema/100
run CONFIG=cpu-encoded DEMOS=100 TASKS=put_item_in_drawer SEEDS=0 OUT=runs/exp/s11/steps4000/cpu-encoded/100 WORK=runs/exp/s11/work/cpu-encoded/100
