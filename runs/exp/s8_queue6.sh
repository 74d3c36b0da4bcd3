#!/usr/bin/env bash
# Session 2026-12-24 (sixth), its last 45 minutes: open_drawer at 100 demos, training seeds 1 and 2
# (cpu-arrivals-arm-ema), for the 3-seed 100-demo cell.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS="1 2"
