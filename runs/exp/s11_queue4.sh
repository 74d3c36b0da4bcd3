#!/usr/bin/env bash
# Session 2026-12-25 (ninth), last: open_drawer's 4,000-step run (100 demos, seed 0), each acting
# checkpoint with its chosen stabilizing one (3000) on 50 validation episodes of seed 43: the
# 100-demo budget curve at five times the selection's resolution. Validation only.
set -uo pipefail
cd "$(dirname "$0")/../.."
R=runs/exp/s11/work/cpu-arrivals-arm-ema/100/open_drawer/none/seed0
for a in 1000 2000 3000 4000; do
  echo "=== $(date -u +%H:%M:%S) acting $a stabilizing 3000"
  PYTHONPATH=/tmp/s11/policies .venv/bin/python -m bimanual.cli eval --run $R --task open_drawer --seed 43 --episodes 50 --workers 2 \
    --acting-step $a --stabilizing-step 3000 --out "runs/exp/s11/val50/drawer100-4000-a$a-s3000" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
done
echo "=== $(date -u +%H:%M:%S) done"
