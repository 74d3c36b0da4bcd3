#!/usr/bin/env bash
# Session 2026-12-21: cpu (encoder variant) against cpu-unet on open_drawer, same seeds, budget, selection, test.
set -uo pipefail
cd /work/main; source .venv/bin/activate
COMMON=(--steps 1000 --checkpoint-every 250 --val-every 250 --seed 0 --val-episodes 10 --episodes 25 --workers 2 --no-progress)
t=open_drawer
for c in cpu-unet cpu; do
  echo "== $(date +%T) ablate $c $t"
  bimanual ablate --task $t --data data/${t}_10.h5 --val-data data/${t}_val5.h5 --heads 0 --config $c \
    "${COMMON[@]}" --work runs/exp/$c --out runs/exp/$c-export
done
echo "== $(date +%T) done"
