#!/usr/bin/env bash
# Session 2026-12-24 (eighth), after s10_queue1.sh (replaces s10_queue2.sh, stopped before it ran):
# (1) `bimanual eval --idle-limit K` (a stay after K steps with both arms held moves instead) on
# the 10-demo ensembles of the three tasks whose acting network has the stay class, 50 validation
# episodes of seed 43 each, K = 2 and 4 (without it: runs/exp/s9/val50/ens-*10);
# (2) the 100-demo hand_over_item and open_jar ensembles, validation then test.
set -uo pipefail
cd "$(dirname "$0")/../.."
while pgrep -f s10_queue1.sh > /dev/null; do sleep 30; done
for cell in put_item_in_drawer:cpu-encoded hand_over_item:cpu-encoded-arrivals open_jar:cpu-encoded; do
  t=${cell%%:*} e=results/${cell#*:}/10/${cell%%:*}/none/ensemble
  for k in 2 4; do
    echo "=== $(date -u +%H:%M:%S) $t 10-demo ensemble, idle limit $k, validation"
    .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seed 43 --episodes 50 --workers 2 \
      --idle-limit $k --out "runs/exp/s10/val50/ens-${t}10-idle$k" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
  done
done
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
