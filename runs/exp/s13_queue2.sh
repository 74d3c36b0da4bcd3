#!/usr/bin/env bash
# Replaces s13_queue1.sh's last two runs (it was stopped while seed 0 trained, which went on):
# put item at 10 demos, 4,000 steps, training seed 1, after seed 0's results.sh exits. Seed 2 does
# not fit this session (~35 min a seed on this machine, with the session's fresh-clone test run
# after it), so the cell stays at the seeds that ran; none is chosen by its test result.
set -uo pipefail
cd /work/main
while pgrep -f "scripts/results.sh" > /dev/null; do sleep 15; done
run() { echo "=== $(date -u +%H:%M:%S) $*"; env PYTHONPATH=/tmp/s12/policies "$@" ORACLE=0 CONTROL_TASKS= ABLATION=0 \
  bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading weights" | tail -12; echo "=== $(date -u +%H:%M:%S) done"; }
run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS=1 STEPS=4000 \
  OUT=results/cpu-encoded-4000/10 WORK=runs/results/cpu-encoded-4000/10
