#!/usr/bin/env bash
# Session 2026-12-25 (twelfth): after s14_queue2.sh. (1) The three 10-demo seeds of
# cpu-arrivals-arm-ema-cmdstab as one policy (bimanual ensemble): 50 validation episodes of seed 43,
# then the 100 test episodes. (2) The config at 100 demos, training seeds 0-2 (the README's 100-demo
# open_drawer cell is cpu-arrivals-arm-ema's 176/300 = 59 %).
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/tmp/WT3/policies
while pgrep -f "s14_queue2[.]sh" >/dev/null; do sleep 15; done
while pgrep -f "scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
c=cpu-arrivals-arm-ema-cmdstab t=open_drawer e=results/cpu-arrivals-arm-ema-cmdstab/10/open_drawer/none/ensemble
[ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs results/$c/10/$t/none/seed{0,1,2} --out "$e"
echo "=== $(date -u +%H:%M:%S) $t 10-demo ensemble validation"
.venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seed 43 --episodes 50 --workers 2 \
  --out "runs/exp/s14/val50/ens-cmdstab10" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
echo "=== $(date -u +%H:%M:%S) $t 10-demo ensemble test"
.venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seeds 88 89 90 91 --episodes 25 --workers 2 \
  --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -5
run() { echo "=== $(date -u +%H:%M:%S) $*"; env "$@" bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
export ABLATION=0 ORACLE=0 CONTROL_TASKS=
run CONFIG=$c DEMOS=100 TASKS=$t SEEDS="0 1 2"
echo "=== $(date -u +%H:%M:%S) done"
