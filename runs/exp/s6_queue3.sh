#!/usr/bin/env bash
# Session 2026-12-24 (fourth): hand_over_item with 100 demos under cpu-encoded-arrivals scored
# 83/100 at training seed 0 (validation 6/10): seeds 1 and 2; then the 10-demo cell's controls
# (ORACLE and RANDOM-INIT at seed 0).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s6_queue[12][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=100 TASKS=hand_over_item SEEDS="1 2" ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0" ORACLE=1 CONTROL_TASKS=hand_over_item
# (stopped at 12:07 before it began: its cells moved to s6_queue4.sh)
