#!/usr/bin/env bash
# Session 2026-12-24, after s3_queue3.sh's put item cell (the mirror hand-over cell dropped: the
# mirror lost on open_drawer): two more training seeds of the open_jar 100-demo cell, then hold
# keyframes + commanded labels on put item.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "results_exp[.]sh" >/dev/null; do sleep 15; done
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash runs/exp/results_exp.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu DEMOS=100 TASKS=open_jar SEEDS="1 2"
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--label-pose commanded --hold-keyframes" OUT=runs/exp/s3/labels-holds/10 WORK=runs/exp/s3/labels-holds-work
