#!/usr/bin/env bash
# Session 2026-12-25 (ninth): put item at 100 demos, 4,000 steps, training seeds 1 and 2
# (cpu-encoded; seed 0 scored 44/100 at 4,000 steps against 24/100 at 1,000, validation 5/10
# against 4/10, and was moved from runs/exp/s11/steps4000 to results/cpu-encoded-4000), then the
# three seeds as one policy: 50 validation episodes of seed 43, then the 100 test episodes.
# Policies package: worktree /tmp/s11 of f679c10.
set -uo pipefail
cd "$(dirname "$0")/../.."
echo "=== $(date -u +%H:%M:%S) put item 100 demos 4000 steps, seeds 1 2"
env PYTHONPATH=/tmp/s11/policies CONFIG=cpu-encoded DEMOS=100 TASKS=put_item_in_drawer SEEDS="1 2" ORACLE=0 CONTROL_TASKS= ABLATION=0 \
  STEPS=4000 OUT=results/cpu-encoded-4000/100 WORK=runs/exp/s11/work/cpu-encoded/100 \
  bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading weights" | tail -20
t=put_item_in_drawer e=results/cpu-encoded-4000/100/put_item_in_drawer/none/ensemble
[ -d "$e" ] || PYTHONPATH=/tmp/s11/policies .venv/bin/python -m bimanual.cli ensemble --runs results/cpu-encoded-4000/100/$t/none/seed{0,1,2} --out "$e"
echo "=== $(date -u +%H:%M:%S) ensemble validation"
PYTHONPATH=/tmp/s11/policies .venv/bin/python -m bimanual.cli eval --run "$e" --task $t --seed 43 --episodes 50 --workers 2 \
  --out "runs/exp/s11/val50/ens-${t}100-4000" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
echo "=== $(date -u +%H:%M:%S) ensemble test"
PYTHONPATH=/tmp/s11/policies .venv/bin/python -m bimanual.cli eval --run "$e" --task $t --seeds 88 89 90 91 --episodes 25 --workers 2 \
  --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -5
echo "=== $(date -u +%H:%M:%S) done"
