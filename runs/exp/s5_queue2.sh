#!/usr/bin/env bash
# Session 2026-12-24 (third). open_drawer's traces (results/cpu/10/open_drawer, 100 test episodes):
# in 19 of its 26 timeouts the acting hand goes to the handle with open fingers, then pulls closed,
# and again: the close at the handle is skipped. `--arrivals merge` makes "stop at the handle" and
# "close there" one call, as the expert's. Then the ORACLE seeds of s5_queue.sh.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--arrivals merge" OUT=runs/exp/s5/arrivals/10 WORK=runs/exp/s5/arrivals-work
