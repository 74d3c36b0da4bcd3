#!/usr/bin/env bash
# Session 2026-12-24 (fifth): open_drawer with the expert's handle approach chosen in a fixed order of
# preference (Cabinet::handle_plans_by_preference; the demos re-recorded, the old ones moved to
# data/cheapest-approach/), under the 10-demo headline config cpu-arrivals-arm-ema, seed 0 first, into an
# experiment folder; then s7_queue1.sh's open_jar ORACLE seeds 1 and 2; then the drawer's seeds 1-2
# and its 100-demo cell.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
P=runs/exp/s7/pref
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0" ORACLE=0 CONTROL_TASKS= OUT=$P/cpu-arrivals-arm-ema/10 WORK=$P-work/cpu-arrivals-arm-ema/10
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar SEEDS="1 2" ORACLE=1 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="1 2" ORACLE=0 CONTROL_TASKS= OUT=$P/cpu-arrivals-arm-ema/10 WORK=$P-work/cpu-arrivals-arm-ema/10
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS="0" ORACLE=0 CONTROL_TASKS= OUT=$P/cpu-arrivals-arm-ema/100 WORK=$P-work/cpu-arrivals-arm-ema/100
# (stopped at 15:09 during the open_jar ORACLE cells, which finish on their own; the drawer's 100-demo cell gave way to put item's ORACLE and RANDOM-INIT cells in s7_queue3.sh)
