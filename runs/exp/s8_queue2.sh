#!/usr/bin/env bash
# Session 2026-12-24 (sixth): the offset head on open_drawer (cpu-arrivals-arm-ema, 10 demos, training
# seeds 0-2): with labels at the expert's commanded target (so the stabilizing hand is sent where the
# expert sent it, 7 mm into the cabinet top, not to the voxel centre), then commanded labels alone.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s8_queue1[.]sh" >/dev/null; do sleep 15; done
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--translation-offset --label-pose commanded" OUT=runs/exp/s8/offset-commanded/10 WORK=runs/exp/s8/offset-commanded-work/10
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--label-pose commanded" OUT=runs/exp/s8/commanded/10 WORK=runs/exp/s8/commanded-work/10
# (stopped 17:42: the offset head's first design (5f5258c; the heads read 25^3 features, blind to which of a cell's 8 voxels) was trained at seed 0, but its selection failed: the code changed under it. Replaced by s8_queue3.sh)
