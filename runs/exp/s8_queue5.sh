#!/usr/bin/env bash
# Session 2026-12-24 (sixth), after s8_queue4: commanded labels alone also on 50 validation episodes of seed 43.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s8/policies
while pgrep -f "s8_queue4[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
echo "=== $(date -u +%H:%M:%S) validation, 50 episodes of seed 43"
for k in 0 1 2; do
  .venv/bin/python -m bimanual.cli eval --run runs/exp/s8/commanded/10/open_drawer/none/seed$k --task open_drawer \
    --seed 43 --episodes 50 --workers 2 --out "runs/exp/s8/val50/commanded/seed$k" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -2
done
echo "=== $(date -u +%H:%M:%S) done"
