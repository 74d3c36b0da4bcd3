#!/usr/bin/env bash
# Screening U-Net fine-level variants on held-out accuracy (open_drawer, 500 steps, val every 250).
set -uo pipefail
cd /work/main; source .venv/bin/activate
for c in cpu-decoder cpu-unet-add; do
  echo "== $(date +%T) train $c"
  bimanual train --data data/open_drawer_10.h5 --val-data data/open_drawer_val5.h5 --config $c --steps 500 \
    --checkpoint-every 250 --val-every 250 --seed 0 --out runs/exp/screen/$c --no-progress
done
echo "== $(date +%T) done"
