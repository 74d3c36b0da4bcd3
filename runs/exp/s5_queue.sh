#!/usr/bin/env bash
# Session 2026-12-24 (third): the ORACLE cells of the README's headline configs, 3 training seeds
# (the none cells exist and are reused by results.sh).
set -uo pipefail
cd "$(dirname "$0")/../.."
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu-encoded DEMOS=10 TASKS=open_jar SEEDS="0 1 2" CONTROL_TASKS= ABLATION=0
run CONFIG=cpu-encoded DEMOS=10 TASKS=hand_over_item SEEDS="1 2" CONTROL_TASKS= ABLATION=0
# (stopped after open_jar oracle seed 0: s5_queue2.sh runs the arrivals cells first, then the rest)
