#!/usr/bin/env bash
# Session 2026-12-24 (seventh): put_item_in_drawer, 10 demos, cpu-encoded with the stay map
# (--stay-map), and with the stay class for both roles; training seed 0. From a worktree of the
# commit that adds the option.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s9b/policies
while pgrep -f "s9_queue1[.]sh" >/dev/null; do sleep 15; done
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS= CONFIG=cpu-encoded TASKS=put_item_in_drawer
run SEEDS=0 EXTRA="--stay-map" OUT=runs/exp/s9/staymap WORK=runs/exp/s9/staymap-work
run SEEDS=0 EXTRA="--stay-map --stay-roles acting stabilizing" OUT=runs/exp/s9/staymap2 WORK=runs/exp/s9/staymap2-work
