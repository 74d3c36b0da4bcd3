#!/usr/bin/env bash
# Session 2026-12-24 (second): repeat keyframes dropped (`--repeats drop`), 10 demos, training seed 0.
# The giving hand of hand_over_item re-sent its grasp pose forever (a no-op keyframe after the
# gripper change); these cells measure dropping those calls, with the receiving hand's stay class.
set -uo pipefail
cd "$(dirname "$0")/../.."
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu DEMOS=10 TASKS=hand_over_item EXTRA="--repeats drop --stay-class --stay-roles acting" OUT=runs/exp/s4/repeats-stay-acting/10 WORK=runs/exp/s4/repeats-stay-acting-work
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--repeats drop" OUT=runs/exp/s4/repeats/10 WORK=runs/exp/s4/repeats-work
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--repeats drop --stay-class --stay-roles acting" OUT=runs/exp/s4/repeats-stay-acting/10 WORK=runs/exp/s4/repeats-stay-acting-work
# (put_item_in_drawer line above not run: the queue was stopped after open_drawer for s4_queue2.sh)
