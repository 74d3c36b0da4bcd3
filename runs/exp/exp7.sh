#!/usr/bin/env bash
# The committed cpu-unet none runs on test seeds 89-91 (100 test episodes per task with seed 88).
set -uo pipefail
cd /work/main; source .venv/bin/activate
for t in open_jar open_drawer put_item_in_drawer hand_over_item; do
  echo "== $(date +%T) $t"
  bimanual eval --run results/cpu-unet/10/$t/none/seed0 --task $t --episodes 25 --seeds 89 90 91 --workers 2 --no-progress
done
echo "== $(date +%T) done"
