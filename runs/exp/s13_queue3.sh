#!/usr/bin/env bash
# After s13_queue2.sh (seed 1), if it ends before 08:15 UTC: seed 2 of the same cell (put item, 10
# demos, 4,000 steps), so that it has three training seeds; started only by the clock, never by a
# result. Stopped unfinished if the session ends first.
set -uo pipefail
cd /work/main
while pgrep -f "s13_queue2.sh" > /dev/null; do sleep 15; done
if [ "$(date -u +%H%M)" -gt 0815 ]; then echo "=== $(date -u +%H:%M:%S) too late for seed 2"; exit 0; fi
run() { echo "=== $(date -u +%H:%M:%S) $*"; env PYTHONPATH=/tmp/s12/policies "$@" ORACLE=0 CONTROL_TASKS= ABLATION=0 \
  bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading weights" | tail -12; echo "=== $(date -u +%H:%M:%S) done"; }
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS=2 STEPS=4000 \
  OUT=results/cpu-encoded-4000/10 WORK=runs/results/cpu-encoded-4000/10
