#!/usr/bin/env bash
# Session 2026-12-24, after s3_queue.sh: experiments at 10 demos, training seed 0, checkpoints chosen
# on validation (seed 43), tested on 88-91; holds re-send the last target (hold=commanded).
#   labels aimed at the expert's commanded targets (--label-pose commanded): open_drawer, put item
#   (with hold keyframes); the mirror augmentation (config cpu-mirror) on open_drawer, hand_over,
#   put item; mirror + commanded labels on open_drawer.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f "s3_queue[.]sh" >/dev/null; do sleep 20; done
export ORACLE=0 CONTROL_TASKS= ABLATION=0
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash runs/exp/results_exp.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run CONFIG=cpu DEMOS=10 TASKS=open_drawer EXTRA="--label-pose commanded" OUT=runs/exp/s3/labels/10 WORK=runs/exp/s3/labels-work
run CONFIG=cpu DEMOS=10 TASKS=hand_over_item EXTRA="--label-pose commanded --stay-class --stay-roles acting" OUT=runs/exp/s3/labels-stay-acting/10 WORK=runs/exp/s3/labels-stay-acting-work
run CONFIG=cpu-mirror DEMOS=10 TASKS=open_drawer
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--label-pose commanded --hold-keyframes" OUT=runs/exp/s3/labels-holds/10 WORK=runs/exp/s3/labels-holds-work
run CONFIG=cpu DEMOS=10 TASKS=put_item_in_drawer EXTRA="--label-pose commanded --stay-class --stay-roles acting" OUT=runs/exp/s3/labels-stay-acting/10 WORK=runs/exp/s3/labels-stay-acting-work
run CONFIG=cpu-mirror DEMOS=10 TASKS=hand_over_item
run CONFIG=cpu-mirror DEMOS=10 TASKS=open_drawer EXTRA="--label-pose commanded" OUT=runs/exp/s3/mirror-labels/10 WORK=runs/exp/s3/mirror-labels-work
run CONFIG=cpu-mirror DEMOS=10 TASKS=put_item_in_drawer
