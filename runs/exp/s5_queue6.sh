#!/usr/bin/env bash
# Session 2026-12-24 (third): cpu-arrivals' open_drawer seeds 1 and 2 scored 18 and 22 of 100 (seed 0:
# 57); with the arm channel seed 1 scores 42/100, its wrong-side first moves 23 -> 4. Config
# `cpu-arrivals-arm`: its three seeds on open_drawer (seed 1 again under the config's name, as a check
# that it gives the same run), 100 demos, put item; cpu-encoded-arrivals' hand_over_item seeds.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue[345][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=open_drawer SEEDS="0 2"
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="1 2"
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=open_drawer SEEDS="1"
run CONFIG=cpu-arrivals-arm DEMOS=100 TASKS=open_drawer
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0"
run CONFIG=cpu-arrivals-arm DEMOS=10 TASKS=put_item_in_drawer
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=open_jar
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer SEEDS="0"
# (stopped during its first cell, at 09:24: s5_queue7.sh runs the rest with an EMA experiment)
