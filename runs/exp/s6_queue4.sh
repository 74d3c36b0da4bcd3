#!/usr/bin/env bash
# Session 2026-12-24 (fourth): the cells of s6_queue2.sh and s6_queue3.sh left to run, in one queue:
# open_drawer 3,000 steps with PerAct's SE(3) augmentation; hand_over_item with 100 demos under
# cpu-encoded-arrivals (83/100 at training seed 0, validation 6/10), seeds 1 and 2; then the
# 10-demo hand_over_item cell's controls (ORACLE and RANDOM-INIT at seed 0).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0" STEPS=3000 EXTRA="--augment" OUT=runs/exp/s6/drawer-3000-aug/10 WORK=runs/exp/s6/drawer-3000-aug-work ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-encoded-arrivals DEMOS=100 TASKS=hand_over_item SEEDS="1 2" ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0" ORACLE=1 CONTROL_TASKS=hand_over_item
# (stopped at 12:43 during the augmentation cell: the cells after it moved to s6_queue5.sh, the controls without RANDOM-INIT, for time)
