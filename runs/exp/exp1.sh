#!/usr/bin/env bash
# Session 2026-12-21: the new cpu config (pointwise fine level) against cpu-unet, same seeds and budget.
set -uo pipefail
cd /work/main; source .venv/bin/activate
for t in open_drawer open_jar; do
  [ -f data/${t}_10.h5 ] || bimanual demos --task $t --episodes 10 --seed 11 --out data/${t}_10.h5 --no-progress
  [ -f data/${t}_val5.h5 ] || bimanual demos --task $t --episodes 5 --seed 43000 --out data/${t}_val5.h5 --no-progress
done
COMMON=(--steps 1000 --checkpoint-every 250 --val-every 250 --seed 0 --val-episodes 10 --episodes 25 --workers 2 --no-progress)
for t in open_drawer open_jar; do
  echo "== $(date +%T) ablate cpu $t"
  bimanual ablate --task $t --data data/${t}_10.h5 --val-data data/${t}_val5.h5 --heads 0 --config cpu \
    "${COMMON[@]}" --work runs/exp/cpu --out runs/exp/cpu-export
done
echo "== $(date +%T) train cpu-unet open_drawer (side by side held-out accuracy)"
bimanual train --data data/open_drawer_10.h5 --val-data data/open_drawer_val5.h5 --config cpu-unet --steps 1000 \
  --checkpoint-every 250 --val-every 250 --seed 0 --out runs/exp/cpu-unet/open_drawer --no-progress --workers 1
echo "== $(date +%T) done"
