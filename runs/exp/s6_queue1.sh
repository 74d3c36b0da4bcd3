#!/usr/bin/env bash
# Session 2026-12-24 (fourth): the 100-demo column with the 10-demo headline configs.
set -uo pipefail
cd "$(dirname "$0")/../.."
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=100 TASKS=hand_over_item SEEDS="0"
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS="0"
