#!/usr/bin/env bash
# Session 2026-12-25 (ninth), after s11_queue1.sh, in this order:
# (1) open_drawer at 100 demos with the stabilizing press labelled where the expert sent it
#     (--label-pose commanded), 2,000 steps, seed 0. At 100 demos 36-44 of each run's 40-48 failed
#     test episodes pulled the drawer 6 cm and still failed (the press: s7_drawer_stages.py), where
#     at 10 demos other stages failed as often; commanded labels halved those failures at 10 demos.
# (2) the 4,000-step run's acting checkpoints (stabilizing 3000, its chosen) on 50 validation
#     episodes: the 100-demo budget curve beyond 10 episodes' resolution.
# (3) put item at 10 demos, 4,000 steps (cpu-encoded, seed 0): the three 1,000-step runs chose
#     the last acting checkpoint every time.
# (4) open_drawer at 100 demos with PerAct's SE(3) augmentation, 3,000 steps (~1.4x a step's time:
#     about the 30-minute budget), seed 0: the budget curve with augmentation at 100 demos.
# Policies package: worktree /tmp/s11 of f679c10.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s11_queue1[.]sh" >/dev/null; do sleep 30; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env PYTHONPATH=/tmp/s11/policies "$@" ORACLE=0 CONTROL_TASKS= ABLATION=0 \
  bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading weights" | tail -12; echo "=== $(date -u +%H:%M:%S) done"; }
val50() {  # val50 RUN ACTING STABILIZING NAME
  echo "=== $(date -u +%H:%M:%S) val50 $4 acting $2 stabilizing $3"
  PYTHONPATH=/tmp/s11/policies .venv/bin/python -m bimanual.cli eval --run "$1" --task open_drawer --seed 43 --episodes 50 --workers 2 \
    --acting-step "$2" --stabilizing-step "$3" --out "runs/exp/s11/val50/$4-a$2-s$3" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
}
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS=0 STEPS=2000 EXTRA="--label-pose commanded" \
  OUT=runs/exp/s11/commanded2000/cpu-arrivals-arm-ema/100 WORK=runs/exp/s11/work-commanded/cpu-arrivals-arm-ema/100
R=runs/exp/s11/work/cpu-arrivals-arm-ema/100/open_drawer/none/seed0
for a in 1000 2000 3000 4000; do val50 $R $a 3000 steps4000; done
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS=0 STEPS=4000 \
  OUT=runs/exp/s11/steps4000/cpu-encoded/10 WORK=runs/exp/s11/work/cpu-encoded/10
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS=0 STEPS=3000 EXTRA="--augment" \
  OUT=runs/exp/s11/aug3000/cpu-arrivals-arm-ema/100 WORK=runs/exp/s11/work-aug/cpu-arrivals-arm-ema/100
echo "=== $(date -u +%H:%M:%S) all done"
