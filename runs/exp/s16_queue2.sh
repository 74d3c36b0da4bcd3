#!/bin/bash
# Session 2026-12-25 (fourteenth), queue 2 (planned before its results): mirror augmentation for the
# roles whose expert is its own mirror image (runs/exp/s16_mirror_symmetry.py on the training demos):
#  1. put_item_in_drawer, both roles symmetric: the new demos (HANDLE_WAY_UP), cpu-encoded --mirror,
#     training seeds 0-2, against runs/exp/s15/wayup (validation 27/150 on 50 per seed);
#  2. open_drawer, acting only (the stabilizing rests per arm are not mirror images, 11 cm apart in
#     the cabinet frame, which is why cpu-mirror's stabilizing hand went wrong):
#     cpu-arrivals-arm-ema-cmdstab --mirror --mirror-roles acting, seeds 0-2, against the cell's
#     validation 96/150 (runs/exp/s14/val50).
# Each: results.sh (training, selection on 10 validation episodes of seed 43, 100 test episodes),
# then 50 validation episodes of seed 43 per training seed, which decide.
set -e
cd /tmp/WT1
export PYTHONPATH=/tmp/WT1/policies VIRTUAL_ENV=/work/main/.venv
PY=/work/main/.venv/bin/python
echo "=== $(date -u +%H:%M:%S) start: put item, mirror"
OUT=/work/main/runs/exp/s16/put-mirror/10 WORK=/work/main/runs/exp/s16/put-mirror-work/10 \
  CONFIG=cpu-encoded DEMOS=10 EXTRA="--mirror" TASKS=put_item_in_drawer SEEDS="0 1 2" \
  ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s16/put-mirror/10/put_item_in_drawer/none/seed$s \
    --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 --no-progress \
    --out /work/main/runs/exp/s16/val50-put-mirror-seed$s
done
echo "=== $(date -u +%H:%M:%S) open_drawer, mirror for the acting role"
OUT=/work/main/runs/exp/s16/drawer-mirror-acting/10 WORK=/work/main/runs/exp/s16/drawer-mirror-acting-work/10 \
  CONFIG=cpu-arrivals-arm-ema-cmdstab DEMOS=10 EXTRA="--mirror --mirror-roles acting" TASKS=open_drawer SEEDS="0 1 2" \
  ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s16/drawer-mirror-acting/10/open_drawer/none/seed$s \
    --task open_drawer --seed 43 --episodes 50 --workers 2 --no-progress \
    --out /work/main/runs/exp/s16/val50-drawer-mirror-acting-seed$s
done
echo "=== $(date -u +%H:%M:%S) done"
