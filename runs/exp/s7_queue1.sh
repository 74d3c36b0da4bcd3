#!/usr/bin/env bash
# Session 2026-12-24 (fifth): the 10-demo Must-show cells of the headline configs whose experts this
# session leaves alone: hand_over_item (cpu-encoded-arrivals) and open_jar (cpu-encoded), ORACLE at
# training seeds 1 and 2 and the RANDOM-INIT control at seed 0 (the none cells are reused).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0" ORACLE=0 CONTROL_TASKS=hand_over_item
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="1 2" ORACLE=1 CONTROL_TASKS=
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar SEEDS="0" ORACLE=0 CONTROL_TASKS=open_jar
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar SEEDS="1 2" ORACLE=1 CONTROL_TASKS=
# (stopped at 14:33 during the open_jar RANDOM-INIT cell, which finishes on its own; the open_jar ORACLE seeds moved to s7_queue2.sh, after the drawer's new-expert cell)
