#!/bin/bash
# Session 2026-12-25 (thirteenth): the three training seeds of put item's cell on the new demos (the
# handle grasp one way up per arm; cpu-encoded, 10 demos) as one policy: 50 validation episodes of
# seed 43, then the 100 test episodes (seeds 88-91), beside the old cell's ensemble (validation 11/50,
# test 15/100).
set -e
cd /work/main
e=runs/exp/s15/wayup-ens
[ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs runs/exp/s15/wayup/10/put_item_in_drawer/none/seed{0,1,2} --out "$e"
echo "=== $(date -u +%H:%M:%S) validation"
.venv/bin/python -m bimanual.cli eval --run "$e" --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 --no-progress \
  --out runs/exp/s15/diag/val50-wayup-ens
echo "=== $(date -u +%H:%M:%S) test"
.venv/bin/python -m bimanual.cli eval --run "$e" --task put_item_in_drawer --seeds 88 89 90 91 --episodes 25 --workers 2 \
  --no-progress --out "$e/test"
echo "=== $(date -u +%H:%M:%S) done"
