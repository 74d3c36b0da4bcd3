#!/usr/bin/env bash
# Session 2026-12-24 (fifth): after s7_queue2.sh's open_jar ORACLE cells: open_drawer with the
# fixed-order handle approach, training seeds 1 and 2 (seed 0: 35/100); then put_item_in_drawer's
# Must-show controls under its 10-demo headline config cpu-encoded, ORACLE and RANDOM-INIT at seed 0.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
P=runs/exp/s7/pref
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="1 2" ORACLE=0 CONTROL_TASKS= OUT=$P/cpu-arrivals-arm-ema/10 WORK=$P-work/cpu-arrivals-arm-ema/10
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS="0" ORACLE=1 CONTROL_TASKS=put_item_in_drawer
# (appended at 15:35) put item none at training seeds 1 and 2, for the 3-seed headline cell
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS="1 2" ORACLE=0 CONTROL_TASKS=
