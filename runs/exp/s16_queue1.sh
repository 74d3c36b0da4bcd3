#!/bin/bash
# Session 16, queue 1 (planned before its results): composed policies on put item, 10 demos, the
# s15 new-demo runs: acting from one run, stabilizing from another (`bimanual ensemble --acting
# --stabilizing`), each at its own run's chosen checkpoint. 50 validation episodes (seed 43) per
# training seed; no test episodes.
#   combo-nonoise-arm: acting of wayup-nonoise (--start-noise drop), stabilizing of wayup-arm
#   combo-plain-arm:   acting of wayup (new demos, cpu-encoded), stabilizing of wayup-arm
set -e
cd /work/main
for c in combo-nonoise-arm combo-plain-arm; do
  for s in 0 1 2; do
    .venv/bin/python -m bimanual.cli eval --run runs/exp/s16/$c/seed$s --task put_item_in_drawer \
      --seed 43 --episodes 50 --workers 2 --no-progress --out runs/exp/s16/val50-$c-seed$s
  done
done
