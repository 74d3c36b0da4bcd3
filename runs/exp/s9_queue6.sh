#!/usr/bin/env bash
# Session 2026-12-24 (seventh): ensembles of the three training seeds of each 10-demo headline cell
# (results/), 50 validation episodes of seed 43, then the 100 test episodes (seeds 88-91).
# open_drawer's (runs/exp/s9/ens/drawer10) was made and evaluated by hand: validation 35/50, test 55/100.
set -uo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=/work/exp-s9b/policies
for cell in open_jar:cpu-encoded put_item_in_drawer:cpu-encoded hand_over_item:cpu-encoded-arrivals; do
  t=${cell%%:*} c=${cell#*:} e=runs/exp/s9/ens/${cell%%:*}10
  [ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs results/$c/10/$t/none/seed{0,1,2} --out "$e"
  echo "=== $(date -u +%H:%M:%S) $t validation"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s9/val50/ens-${t}10" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
  echo "=== $(date -u +%H:%M:%S) $t test"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seeds 88 89 90 91 --episodes 25 --workers 2 \
    --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -5
done
echo "=== $(date -u +%H:%M:%S) done"
