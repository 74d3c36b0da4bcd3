#!/usr/bin/env bash
# Session 2026-12-24 (third), the last cells: cpu-encoded-arrivals' hand_over_item seed 0 under the
# config's own name (it ran as cpu-encoded --arrivals merge: 58/100), cpu-arrivals-arm's open_drawer
# seed 1 likewise (42/100 as cpu-arrivals --unet-arm-channel), and its 100-demo open_drawer cell.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue[34567][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0"
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=open_drawer SEEDS="1"
run CONFIG=cpu-arrivals-arm DEMOS=100 TASKS=open_drawer
# (stopped during its first cell, at 10:11: the EMA cells scored 46, 34, 43 of 100; s5_queue9.sh runs them under the config cpu-arrivals-arm-ema instead of the last two cells)
