#!/usr/bin/env bash
# Session 2026-12-24 (second), after the attribution cell: hand_over_item with encoded demos and
# the acting network's stay class but repeats kept scored 53/100, so dropping repeats is not what
# made it work. open_drawer with that recipe (repeats kept), to see whether the repeats were what
# cost open_drawer under cpu-encoded (6/100).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s4_queue5[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--stay-class --stay-roles acting" OUT=runs/exp/s4/encoded-stay-acting/10 WORK=runs/exp/s4/encoded-stay-acting-work DATA_EXPERT=encoded-50
