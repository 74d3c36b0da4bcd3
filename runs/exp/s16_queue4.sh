#!/bin/bash
# Session 2026-12-25 (fourteenth), queue 4 (planned before its results; it starts when queue 3 ends):
# hand_over_item's expert is its own mirror image in both roles (runs/exp/s16_mirror_symmetry.py on
# 10 demos of seed 11), so mirrored draws for both roles: cpu-encoded-arrivals --mirror, 10 demos,
# training seeds 0-2; 50 validation episodes of seed 43 per seed, for it and for the README's cell
# (results/cpu-encoded-arrivals/10/hand_over_item, the same config without --mirror).
set -e
while pgrep -f s16_queue3.sh > /dev/null; do sleep 20; done
PY=/work/main/.venv/bin/python
cd /work/main
echo "=== $(date -u +%H:%M:%S) validation of the cell"
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run results/cpu-encoded-arrivals/10/hand_over_item/none/seed$s \
    --task hand_over_item --seed 43 --episodes 50 --workers 2 --no-progress \
    --out runs/exp/s16/val50-hand-cell-seed$s
done
cd /tmp/WT1
export PYTHONPATH=/tmp/WT1/policies VIRTUAL_ENV=/work/main/.venv
echo "=== $(date -u +%H:%M:%S) hand_over_item, mirror"
OUT=/work/main/runs/exp/s16/hand-mirror/10 WORK=/work/main/runs/exp/s16/hand-mirror-work/10 \
  CONFIG=cpu-encoded-arrivals DEMOS=10 EXTRA="--mirror" TASKS=hand_over_item SEEDS="0 1 2" \
  ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s16/hand-mirror/10/hand_over_item/none/seed$s \
    --task hand_over_item --seed 43 --episodes 50 --workers 2 --no-progress \
    --out /work/main/runs/exp/s16/val50-hand-mirror-seed$s
done
echo "=== $(date -u +%H:%M:%S) done"
