#!/usr/bin/env bash
# Session 2026-12-24 (third), after s5_queue2.sh: `--arrivals merge` on open_drawer scored 57/100
# against cpu's 29/100 (validation 8/10 against 7/10). The config `cpu-arrivals` (cpu + arrivals
# merge) on the other tasks and seeds; the same switch on cpu-encoded's hand_over_item and open_jar.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue2[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-arrivals DEMOS=10 TASKS=put_item_in_drawer
run CONFIG=cpu-encoded DEMOS=10 TASKS=hand_over_item EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer SEEDS="1 2"
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer SEEDS="0"
# appended while it ran: the 100-demo column with cpu-arrivals (the same 1,000 steps), and arrivals
# merged with repeats dropped on open_drawer (the stabilizing hand lifts off the top after its press:
# the label of the state above the top is a repeat of that pose).
run CONFIG=cpu-arrivals DEMOS=100 TASKS=open_drawer
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--arrivals merge --repeats drop" OUT=runs/exp/s5/arrivals-repeats/10 WORK=runs/exp/s5/arrivals-repeats-work
run CONFIG=cpu-arrivals DEMOS=100 TASKS=put_item_in_drawer
# appended: the arm's side as a U-Net input channel cut open_drawer's wrong-side first moves 7 -> 1 of
# 25 on 2026-12-1x, when the episodes then failed at the grasp; with arrivals merged, 11 of the 43
# failures of 100 are that first move (IK fails).
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer EXTRA="--unet-arm-channel" OUT=runs/exp/s5/arrivals-armchannel/10 WORK=runs/exp/s5/arrivals-armchannel-work
# (stopped during the open_drawer seeds 1-2 cell: s5_queue4.sh runs the rest, reordered)
