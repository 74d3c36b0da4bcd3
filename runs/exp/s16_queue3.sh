#!/bin/bash
# Session 2026-12-25 (fourteenth), queue 3 (planned before its results; it starts when queue 2 ends):
#  1. the put item mirror cell's three seeds as one policy (results/cpu-encoded-mirror, 10 demos):
#     50 validation episodes of seed 43, then the 100 test episodes;
#  2. put item, mirrored draws that teach the rotation too (--mirror --mirror-rotation either:
#     the reflected grasp or it half a turn about the approach axis, the nearer): on validation
#     with --mirror alone the stabilizing handle grasp and the acting wait improve (never holds
#     the handle 42 -> 26, waits 25 -> 14 of 150 against the plain new-demo runs) and the acting
#     item grasp fails more (23 -> 46); mirrored draws carry no rotation loss.
#     Training seeds 0-2, then 50 validation episodes of seed 43 per seed, against 37/150.
set -e
while pgrep -f s16_queue2.sh > /dev/null; do sleep 20; done
cd /work/main
PY=/work/main/.venv/bin/python
e=results/cpu-encoded-mirror/10/put_item_in_drawer/none/ensemble
[ -d "$e" ] || $PY -m bimanual.cli ensemble --runs results/cpu-encoded-mirror/10/put_item_in_drawer/none/seed{0,1,2} --out "$e"
echo "=== $(date -u +%H:%M:%S) ensemble: validation"
$PY -m bimanual.cli eval --run "$e" --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 --no-progress \
  --out runs/exp/s16/val50-put-mirror-ens
echo "=== $(date -u +%H:%M:%S) ensemble: test"
$PY -m bimanual.cli eval --run "$e" --task put_item_in_drawer --seeds 88 89 90 91 --episodes 25 --workers 2 --no-progress
cd /tmp/WT2
export PYTHONPATH=/tmp/WT2/policies VIRTUAL_ENV=/work/main/.venv
echo "=== $(date -u +%H:%M:%S) put item, mirror, rotation either way round"
OUT=/work/main/runs/exp/s16/put-mirror-either/10 WORK=/work/main/runs/exp/s16/put-mirror-either-work/10 \
  CONFIG=cpu-encoded DEMOS=10 EXTRA="--mirror --mirror-rotation either" TASKS=put_item_in_drawer SEEDS="0 1 2" \
  ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s16/put-mirror-either/10/put_item_in_drawer/none/seed$s \
    --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 --no-progress \
    --out /work/main/runs/exp/s16/val50-put-mirror-either-seed$s
done
echo "=== $(date -u +%H:%M:%S) done"
