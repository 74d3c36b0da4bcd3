#!/usr/bin/env bash
# Session 2026-12-25 (twelfth): open_drawer (cpu-arrivals-arm-ema, 10 demos, training seeds 0-2) with
# commanded labels for the stabilizing hand only (--label-pose commanded --label-pose-roles stabilizing):
# the sixth session's commanded labels fixed the press (pulled-and-failed 62 -> 36 of 300) but the
# acting hand's pull label then lay past the drawer's stop ("closes, no 6 cm pull" 51 -> 73). This
# keeps the press and leaves the pull's label where the drawer stopped. Then 50 validation episodes
# (seed 43) of the chosen checkpoints, beside the sixth session's 89/150 (achieved) and 92/150 (commanded).
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/tmp/WT/policies
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" \
  EXTRA="--label-pose commanded --label-pose-roles stabilizing" \
  OUT=runs/exp/s14/commanded-stab/10 WORK=runs/exp/s14/commanded-stab-work/10
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for k in 0 1 2; do
  .venv/bin/python -m bimanual.cli eval --run runs/exp/s14/commanded-stab/10/open_drawer/none/seed$k --task open_drawer \
    --seed 43 --episodes 50 --workers 2 --out "runs/exp/s14/val50/commanded-stab/seed$k" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
done
echo "=== $(date -u +%H:%M:%S) done"
