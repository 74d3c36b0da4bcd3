#!/usr/bin/env bash
# Session 2026-12-24 (third): cpu-arrivals on open_drawer, training seed 1: 18/100 (validation 4/10),
# against seed 0's 57/100; 44 of its 82 failures are the stabilizing hand's (IK fails at its first
# move, sent to the other arm's side of the cabinet). The arm's side as a U-Net input channel was
# built for that move; measured here on seeds 0 and 1. Then s5_queue4.sh's cells.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s5_queue[34][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer SEEDS="1 0" EXTRA="--unet-arm-channel" OUT=runs/exp/s5/arrivals-armchannel/10 WORK=runs/exp/s5/arrivals-armchannel-work
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="1 2"
run CONFIG=cpu-arrivals DEMOS=10 TASKS=open_drawer SEEDS="0"
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--arrivals merge --repeats drop" OUT=runs/exp/s5/arrivals-repeats/10 WORK=runs/exp/s5/arrivals-repeats-work
run CONFIG=cpu-arrivals DEMOS=100 TASKS=open_drawer
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer EXTRA="--arrivals merge" OUT=runs/exp/s5/encoded-arrivals/10 WORK=runs/exp/s5/encoded-arrivals-work
run CONFIG=cpu-encoded-arrivals DEMOS=10 TASKS=hand_over_item SEEDS="0"
# (stopped at 09:13 during the arm channel's seed 0 (seed 1: 42/100); s5_queue6.sh runs the config cpu-arrivals-arm instead)
