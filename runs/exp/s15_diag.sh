#!/bin/bash
# Session 2026-12-25 (thirteenth): put item's 10-demo cell (cpu-encoded, seeds 0-2) on 50 validation
# episodes of seed 43, with the traces that record held objects and object positions (diagnosis only).
set -e
cd /work/main
for s in 0 1 2; do
  .venv/bin/python -m bimanual.cli eval --run results/cpu-encoded/10/put_item_in_drawer/none/seed$s \
    --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 --out runs/exp/s15/diag/val50-put10-seed$s
done
