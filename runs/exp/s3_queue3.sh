#!/usr/bin/env bash
# Session 2026-12-24, after s3_queue2.sh's hand-over cell: the rest of the experiments, and two more
# training seeds of the open_jar 100-demo cell.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "results_exp[.]sh|s3_queue[.]sh" >/dev/null; do sleep 15; done
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash runs/exp/results_exp.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu-mirror DEMOS=10 TASKS=open_drawer
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--label-pose commanded --stay-class --stay-roles acting" OUT=runs/exp/s3/labels-stay-acting/10 WORK=runs/exp/s3/labels-stay-acting-work
run CONFIG=cpu DEMOS=100 TASKS=open_jar SEEDS="1 2"
run CONFIG=cpu-mirror DEMOS=10 TASKS=hand_over_item
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--label-pose commanded --hold-keyframes" OUT=runs/exp/s3/labels-holds/10 WORK=runs/exp/s3/labels-holds-work
