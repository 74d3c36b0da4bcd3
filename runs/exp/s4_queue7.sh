#!/usr/bin/env bash
# Session 2026-12-24 (second), last cell: put_item_in_drawer with the hand-over's working pieces
# (encoded demos + the acting network's stay class, repeats kept).
set -uo pipefail
cd "$(dirname "$0")/../.."
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--stay-class --stay-roles acting" OUT=runs/exp/s4/encoded-stay-acting/10 WORK=runs/exp/s4/encoded-stay-acting-work DATA_EXPERT=encoded-50
