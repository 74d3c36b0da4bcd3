#!/usr/bin/env bash
# Session 2026-12-24 (eighth), after s10_queue3.sh: open_drawer's 10-demo headline cell
# (cpu-arrivals-arm-ema) gets training seeds 3, 4 and 5 (code of /tmp/base: cb9af6d with ca3df1f's
# inference path, so the configs match seeds 0-2's), then two more ensembles on 50 validation
# episodes of seed 43 and the 100 test episodes: seeds 3-5 (a second ensemble of three) and 0-5 (six).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f s10_queue3.sh > /dev/null; do sleep 20; done
echo "=== $(date -u +%H:%M:%S) open_drawer 10 demos, seeds 3 4 5"
PYTHONPATH=/tmp/base/policies CONFIG=cpu-arrivals-arm-ema DEMOS=10 TASKS=open_drawer SEEDS="3 4 5" ORACLE=0 \
  CONTROL_TASKS= ABLATION=0 bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading" | grep "success\|seed" | tail -20
c=results/cpu-arrivals-arm-ema/10/open_drawer/none
for name in 345:"3 4 5" 012345:"0 1 2 3 4 5"; do
  e=runs/exp/s10/ens/drawer10-${name%%:*} seeds=${name#*:}
  runs=(); for s in $seeds; do runs+=("$c/seed$s"); done
  [ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs "${runs[@]}" --out "$e"
  echo "=== $(date -u +%H:%M:%S) $e validation"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task open_drawer --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s10/val50/ens-drawer10-${name%%:*}" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
  echo "=== $(date -u +%H:%M:%S) $e test"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task open_drawer --seeds 88 89 90 91 --episodes 25 --workers 2 \
    --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
done
echo "=== $(date -u +%H:%M:%S) done"
