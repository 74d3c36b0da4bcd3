#!/usr/bin/env bash
# Session 2026-12-24 (fourth): put item with one call to grasp and the acting hand's stays
# (cpu-encoded-arrivals); the budget (3,000 steps) with and without PerAct's SE(3) augmentation
# on open_drawer's headline config; put item with the arm channel and EMA on top.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s6_queue1[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=put_item_in_drawer SEEDS="0"
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0" STEPS=3000 OUT=runs/exp/s6/drawer-3000/10 WORK=runs/exp/s6/drawer-3000-work
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0" STEPS=3000 EXTRA="--augment" OUT=runs/exp/s6/drawer-3000-aug/10 WORK=runs/exp/s6/drawer-3000-aug-work
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=put_item_in_drawer SEEDS="0" EXTRA="--unet-arm-channel --ema 0.99" OUT=runs/exp/s6/put-encarr-arm-ema/10 WORK=runs/exp/s6/put-encarr-arm-ema-work
# (stopped at 12:07 after the 3,000-step cell began: the last two cells moved to s6_queue4.sh; put item under cpu-encoded-arrivals scored 4/100, so its arm-channel + EMA cell was dropped)
