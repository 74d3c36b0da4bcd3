#!/usr/bin/env bash
# Session 2026-12-24 (seventh), after s9_queue6: snapshot ensembles (one run's checkpoints 250, 500,
# 750, 1000 for both roles) of open_drawer's three 10-demo training seeds (cpu-arrivals-arm-ema), on
# 50 validation episodes of seed 43 (the single runs' chosen checkpoints: 34, 28, 27 of 50).
# Worktree at 329641744b15d0264b981739da00691b81823bbb.
set -uo pipefail
cd "$(dirname "$0")/../.."
git -C /work/exp-s9c checkout -q --detach 329641744b15d0264b981739da00691b81823bbb 2>/dev/null || git worktree add --detach /work/exp-s9c 329641744b15d0264b981739da00691b81823bbb
export PYTHONPATH=/work/exp-s9c/policies
while pgrep -f "s9_queue6[.]sh" >/dev/null; do sleep 15; done
for k in 0 1 2; do
  e=runs/exp/s9/ens/drawer10-snap-seed$k
  [ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs runs/results/cpu-arrivals-arm-ema/10/open_drawer/none/seed$k \
    --checkpoints 250 500 750 1000 --out "$e"
  echo "=== $(date -u +%H:%M:%S) seed $k validation"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task open_drawer --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s9/val50/ens-drawer10-snap/seed$k" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
done
echo "=== $(date -u +%H:%M:%S) done"
