#!/bin/bash
# Session 2026-12-25 (thirteenth): put item's expert with one way up per arm for the handle grasp
# (HANDLE_WAY_UP, uncommitted in main while measured; main's extension built with it). cpu-encoded,
# 10 demos recorded anew (in the worktree's data/), training seeds 0-2; then 50 validation episodes
# of seed 43 per seed (the adoption is decided there, against the same config's 23/150 on the old
# demos: runs/exp/s15/diag).
set -e
cd /tmp/WT1
export PYTHONPATH=/tmp/WT1/policies VIRTUAL_ENV=/work/main/.venv
PY=/work/main/.venv/bin/python
echo "=== $(date -u +%H:%M:%S) start"
OUT=/work/main/runs/exp/s15/wayup/10 WORK=/work/main/runs/exp/s15/wayup-work/10 CONFIG=cpu-encoded DEMOS=10 \
  TASKS=put_item_in_drawer SEEDS="0 1 2" ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s15/wayup/10/put_item_in_drawer/none/seed$s --task put_item_in_drawer \
    --seed 43 --episodes 50 --workers 2 --no-progress --out /work/main/runs/exp/s15/diag/val50-wayup-seed$s
done
echo "=== $(date -u +%H:%M:%S) done"
