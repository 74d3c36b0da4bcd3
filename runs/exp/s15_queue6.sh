#!/bin/bash
# Session 2026-12-25 (thirteenth): the new demos (the handle grasp one way up per arm) under
# cpu-encoded with --start-noise drop. Why: on validation the acting hand of cpu-encoded waits with
# the drawer open; at those calls the network mostly does not predict its stay class but its own
# voxel at home, a hold (runs/exp/s15_wait_probe.py: 3 of 4 episodes; the time feature moves the
# stay margin by ~0.01 per call). The only label that says "at home, go to where you are" is the
# start-noise move's (a random offset of 1-2 cm), the acting hand's first call in 8 of the 10 demos.
# Training seeds 0-2, then 50 validation episodes of seed 43 per seed, against 27/150 with it kept.
set -e
cd /tmp/WT2
export PYTHONPATH=/tmp/WT2/policies VIRTUAL_ENV=/work/main/.venv
PY=/work/main/.venv/bin/python
echo "=== $(date -u +%H:%M:%S) start"
OUT=/work/main/runs/exp/s15/wayup-nonoise/10 WORK=/work/main/runs/exp/s15/wayup-nonoise-work/10 \
  CONFIG=cpu-encoded DEMOS=10 EXTRA="--start-noise drop" TASKS=put_item_in_drawer SEEDS="0 1 2" \
  ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for s in 0 1 2; do
  $PY -m bimanual.cli eval --run /work/main/runs/exp/s15/wayup-nonoise/10/put_item_in_drawer/none/seed$s \
    --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 --no-progress \
    --out /work/main/runs/exp/s15/diag/val50-wayup-nonoise-seed$s
done
echo "=== $(date -u +%H:%M:%S) done"
