#!/usr/bin/env bash
# Session 2026-12-24 (seventh): put_item_in_drawer at 100 demos under its 10-demo headline config
# (cpu-encoded), training seed 0; from a worktree of the session's first commit, so edits here do not reach it.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s9/policies
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-encoded DEMOS=100 TASKS=put_item_in_drawer SEEDS="0"
