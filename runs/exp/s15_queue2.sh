#!/bin/bash
# Session 2026-12-25 (thirteenth), after s15_queue1.sh: the same demos (one way up per arm for the
# handle grasp) with the arm's side as a U-Net input channel (--unet-arm-channel; cpu-encoded has the
# arm only as an input of the heads). Why: the stabilizing hand's first move, the pre-grasp pose in
# front of the handle, is 6-10 cm back along an approach turned towards the arm's own base, so its
# voxel differs by arm, and without the arm in the U-Net the Q-map cannot tell which; on validation
# (runs/exp/s15/diag, the old cell) that move was off by a median 2.3 voxels, mostly across (y), the
# grasp on the handle itself by 1.5. open_drawer gained from the same channel (cpu-arrivals-arm).
# Training seeds 0-2, then 50 validation episodes of seed 43 per seed.
set -e
cd /tmp/WT1
export PYTHONPATH=/tmp/WT1/policies VIRTUAL_ENV=/work/main/.venv
PY=/work/main/.venv/bin/python
while pgrep -f "s15_queue1[.]sh" >/dev/null; do sleep 15; done
echo "=== $(date -u +%H:%M:%S) start"
OUT=/work/main/runs/exp/s15/wayup-arm/10 WORK=/work/main/runs/exp/s15/wayup-arm-work/10 CONFIG=cpu-encoded DEMOS=10 \
  EXTRA="--unet-arm-channel" TASKS=put_item_in_drawer SEEDS="0 1 2" ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s15/wayup-arm/10/put_item_in_drawer/none/seed$s --task put_item_in_drawer \
    --seed 43 --episodes 50 --workers 2 --no-progress --out /work/main/runs/exp/s15/diag/val50-wayup-arm-seed$s
done
echo "=== $(date -u +%H:%M:%S) done"
