#!/usr/bin/env bash
# Session 2026-12-24 (sixth): the offset head (d800567) on open_drawer (cpu-arrivals-arm-ema, 10 demos,
# training seeds 0-2) with labels at the expert's commanded target (the stabilizing hand sent where the
# expert sent it, 7 mm into the cabinet top, not to a voxel centre); then commanded labels alone.
# The policies package comes from a worktree of d800567 (/work/exp-s8), so that edits in this checkout
# do not change a running experiment.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s8/policies
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--translation-offset --label-pose commanded" OUT=runs/exp/s8/offset-local-commanded/10 WORK=runs/exp/s8/offset-local-commanded-work/10
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--label-pose commanded" OUT=runs/exp/s8/commanded/10 WORK=runs/exp/s8/commanded-work/10
# (stopped 18:12 during seed 2 of the offset cells, which went on; s8_queue4.sh follows)
