#!/usr/bin/env bash
# Session 2026-12-24 (third): open_drawer's training seeds disagree (cpu-arrivals 57, 18, 22 of 100;
# cpu-arrivals-arm seed 0 20, seed 1 42), and so do a run's checkpoints on validation (3, 8, 7, 3 of
# 10 at steps 250-1000). An exponential moving average of the weights (--ema 0.99) on
# cpu-arrivals-arm, three seeds; the rest of s5_queue6.sh.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue[3456][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="1 2"
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--ema 0.99" OUT=runs/exp/s5/arrivals-arm-ema/10 WORK=runs/exp/s5/arrivals-arm-ema-work
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=open_drawer SEEDS="1"
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0"
run CONFIG=cpu-arrivals-arm DEMOS=100 TASKS=open_drawer
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=open_jar
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=put_item_in_drawer
# (stopped during the EMA cell, at 09:54: s5_queue8.sh runs hand_over_item's seed 0 first)
