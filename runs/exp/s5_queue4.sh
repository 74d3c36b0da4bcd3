#!/usr/bin/env bash
# Session 2026-12-24 (third), after s5_queue3.sh's first cells: cpu-encoded + arrivals merged scored
# 58/100 on hand_over_item against cpu-encoded's 48/100 (validation 10/10 against 8/10). Config
# `cpu-encoded-arrivals`; the rest of s5_queue3.sh reordered.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue3[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="1 2"
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer SEEDS="0"
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--arrivals merge --repeats drop" OUT=runs/exp/s5/arrivals-repeats/10 WORK=runs/exp/s5/arrivals-repeats-work
run CONFIG=cpu-arrivals DEMOS=100 TASKS=open_drawer
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0"
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer EXTRA="--unet-arm-channel" OUT=runs/exp/s5/arrivals-armchannel/10 WORK=runs/exp/s5/arrivals-armchannel-work
# (stopped before its first cell: the open_drawer seed 1 of cpu-arrivals scored 18/100, most failures the stabilizing hand's first move to the other arm's side; s5_queue5.sh runs the arm channel first)
