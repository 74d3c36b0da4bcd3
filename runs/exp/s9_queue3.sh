#!/usr/bin/env bash
# Session 2026-12-24 (seventh), after s9_queue2: the chosen checkpoints of put_item_in_drawer's
# cpu-encoded seed 0 (results/), with the stay map, and with it for both roles, on 50 validation
# episodes of seed 43 (10 are too few to tell ~10 % apart).
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s9b/policies
while pgrep -f "s9_queue[12][.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for r in base:results/cpu-encoded/10/put_item_in_drawer/none/seed0 staymap:runs/exp/s9/staymap/put_item_in_drawer/none/seed0 \
         staymap2:runs/exp/s9/staymap2/put_item_in_drawer/none/seed0; do
  .venv/bin/python -m bimanual.cli eval --run "${r#*:}" --task put_item_in_drawer --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s9/val50/${r%%:*}/seed0" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
done
echo "=== $(date -u +%H:%M:%S) done"
