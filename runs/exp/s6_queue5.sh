#!/usr/bin/env bash
# Session 2026-12-24 (fourth): after s6_queue4.sh's augmentation cell: hand_over_item with 100
# demos under cpu-encoded-arrivals, seeds 1 and 2; then the 10-demo cell's ORACLE control at seed 0
# (RANDOM-INIT left for lack of time).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=100 TASKS=hand_over_item SEEDS="1 2" ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0" ORACLE=1 CONTROL_TASKS=
