#!/usr/bin/env bash
# Session 2026-12-24 (second): the cpu-encoded config's canonical cells (results/cpu-encoded/...).
# hand_over_item with encoded demos + repeats dropped + the acting network's stay class scored
# 48/100 (validation 8/10) under the name cpu (runs/exp/s4/encoded-repeats-stay-acting/10); here
# every task at 10 demos, seed 0 (hand_over_item's repeats that run), then hand_over_item's seeds
# 1-2 and 100 demos; then the attribution cell and the scripted open_jar baseline of `cpu`.
set -uo pipefail
cd "$(dirname "$0")/../.."
source scripts/env.sh
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu-encoded DEMOS=10 TASKS="hand_over_item put_item_in_drawer open_drawer open_jar"
run CONFIG=cpu-encoded DEMOS=10 TASKS=hand_over_item SEEDS="1 2"
run CONFIG=cpu-encoded DEMOS=100 TASKS=hand_over_item
run CONFIG=cpu DEMOS=10 TASKS=hand_over_item EXTRA="--stay-class --stay-roles acting" OUT=runs/exp/s4/encoded-stay-acting/10 WORK=runs/exp/s4/encoded-stay-acting-work DATA_EXPERT=encoded-50
run CONFIG=cpu DEMOS=10 TASKS=open_jar
run CONFIG=cpu-encoded DEMOS=100 TASKS=put_item_in_drawer
# (stopped at 06:49 after starting the seeds 1-2 line: the rest reordered in s4_queue5.sh)
