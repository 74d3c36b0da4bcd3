#!/usr/bin/env bash
# Session 2026-12-24 (fifth), its last half hour: put_item_in_drawer's ORACLE at training seeds 1 and 2
# (cpu-encoded, 10 demos), for the 3-seed ORACLE cell.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS="1 2" ORACLE=1 CONTROL_TASKS=
