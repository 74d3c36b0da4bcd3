#!/usr/bin/env bash
# Session 2026-12-24 (sixth): open_drawer's Must-show controls under its headline config
# (cpu-arrivals-arm-ema, 10 demos): ORACLE at training seeds 0-2, RANDOM-INIT (1 head) at seed 0.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS=0 ORACLE=1 CONTROL_TASKS=open_drawer
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="1 2" ORACLE=1 CONTROL_TASKS=
