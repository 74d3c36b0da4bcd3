#!/usr/bin/env bash
# Session 2026-12-24 (second), after s4_queue4.sh's hand_over_item seeds 1-2: cpu-encoded scored
# open_jar 75/100 at 10 demos (validation 8/10), so its seeds 1-2 come before the rest.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s4_queue4[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar SEEDS="1 2"
run CONFIG=cpu-encoded DEMOS=100 TASKS=hand_over_item
run CONFIG=cpu DEMOS=10 TASKS=hand_over_item EXTRA="--stay-class --stay-roles acting" OUT=runs/exp/s4/encoded-stay-acting/10 WORK=runs/exp/s4/encoded-stay-acting-work DATA_EXPERT=encoded-50
run CONFIG=cpu DEMOS=10 TASKS=open_jar
run CONFIG=cpu-encoded DEMOS=100 TASKS=put_item_in_drawer
# (stopped at 07:32 during the open_jar baseline line: put item 100 left out; s4_queue6.sh instead)
