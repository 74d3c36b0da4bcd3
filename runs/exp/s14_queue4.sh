#!/usr/bin/env bash
# Session 2026-12-25 (twelfth): after s14_queue3.sh. (1) The 100-demo seeds of
# cpu-arrivals-arm-ema-cmdstab as one policy: 50 validation episodes, the 100 test episodes.
# (2) open_drawer at 10 demos, training seeds 3-5 of the config, so that its cell has the six seeds
# of cpu-arrivals-arm-ema's.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/tmp/WT3/policies
while pgrep -f "s14_queue3[.]sh" >/dev/null; do sleep 15; done
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
c=cpu-arrivals-arm-ema-cmdstab t=open_drawer e=results/cpu-arrivals-arm-ema-cmdstab/100/open_drawer/none/ensemble
if [ -d results/$c/100/$t/none/seed2 ]; then
  [ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs results/$c/100/$t/none/seed{0,1,2} --out "$e"
  echo "=== $(date -u +%H:%M:%S) $t 100-demo ensemble validation"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s14/val50/ens-cmdstab100" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
  echo "=== $(date -u +%H:%M:%S) $t 100-demo ensemble test"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seeds 88 89 90 91 --episodes 25 --workers 2 \
    --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -5
fi
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=$c DEMOS=10 TASKS=$t SEEDS="3 4 5"
echo "=== $(date -u +%H:%M:%S) done"
