#!/usr/bin/env bash
# Session 2026-12-25 (twelfth): open_drawer (cpu-arrivals-arm-ema, 10 demos, training seeds 0-2) with
# the stabilizing hand's commanded labels (s14_queue1.sh, adopted on validation) and dropout (--unet-dropout 0.2: channels of the U-Net's encoder and 13^3 decoder, units of the heads).
# Why: 10 demos are fitted by step ~250 and the three seeds averaged as one policy beat their members
# by 7-14 points, so much of the error is variance. Then 50 validation episodes (seed 43) of the chosen
# checkpoints, beside 96/150 for the same labels without dropout (s14_queue1.sh).
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/tmp/WT2/policies
while pgrep -f "s14_queue1[.]sh" >/dev/null; do sleep 15; done
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="0 1 2" EXTRA="--label-pose commanded --label-pose-roles stabilizing --unet-dropout 0.2" \
  OUT=runs/exp/s14/cmdstab-dropout/10 WORK=runs/exp/s14/cmdstab-dropout-work/10
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for k in 0 1 2; do
  .venv/bin/python -m bimanual.cli eval --run runs/exp/s14/cmdstab-dropout/10/open_drawer/none/seed$k --task open_drawer \
    --seed 43 --episodes 50 --workers 2 --out "runs/exp/s14/val50/cmdstab-dropout/seed$k" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
done
echo "=== $(date -u +%H:%M:%S) done"
