#!/usr/bin/env bash
# Session 2026-12-24 (third): cpu-arrivals-arm with --ema 0.99 scored 46, 34 and 43 of 100 on
# open_drawer (validation 8, 8, 7 of 10) against 20, 42, 35 without. The config
# `cpu-arrivals-arm-ema`, its three seeds under its own name (the same runs, as a check).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue[345678][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2"
