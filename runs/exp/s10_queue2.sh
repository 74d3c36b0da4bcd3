#!/usr/bin/env bash
# STOPPED before it ran anything (23:37): replaced by s10_queue3.sh, which does the same after other runs.
# Session 2026-12-24 (eighth), after s10_queue1.sh: the 100-demo open_jar (cpu) and
# hand_over_item (cpu-encoded-arrivals) cells' three training seeds as one policy, 50 validation
# episodes of seed 43, then the 100 test episodes. Code of a131585 on (one trunk per member).
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f s10_queue1.sh > /dev/null; do sleep 30; done
for cell in hand_over_item:cpu-encoded-arrivals open_jar:cpu; do
  t=${cell%%:*} c=${cell#*:} e=results/${cell#*:}/100/${cell%%:*}/none/ensemble
  [ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs results/$c/100/$t/none/seed{0,1,2} --out "$e"
  echo "=== $(date -u +%H:%M:%S) $t 100-demo ensemble validation"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s10/val50/ens-${t}100" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
  echo "=== $(date -u +%H:%M:%S) $t 100-demo ensemble test"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seeds 88 89 90 91 --episodes 25 --workers 2 \
    --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -5
done
echo "=== $(date -u +%H:%M:%S) done"
