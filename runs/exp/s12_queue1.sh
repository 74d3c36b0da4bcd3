#!/usr/bin/env bash
# 2026-12-25 (tenth): put item's demos curve at the 1,000-step budget: 25 and 50 demos, `cpu-encoded`,
# training seed 0 (the 10- and 100-demo cells of this config are in results/). A worktree of bc564d6
# (/tmp/s12) is the policies package, so edits in main do not reach the runs.
set -euo pipefail
cd /work/main
for n in 25 50; do
  echo "== $(date -u +%H:%M:%S) put_item_in_drawer, $n demos"
  env PYTHONPATH=/tmp/s12/policies CONFIG=cpu-encoded DEMOS=$n TASKS=put_item_in_drawer SEEDS=0 STEPS=1000 \
    ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
done
echo "== $(date -u +%H:%M:%S) done"
