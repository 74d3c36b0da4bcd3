#!/usr/bin/env bash
# 2026-12-25 (tenth): after queue1's 25-demo put item cell, instead of its 50-demo one (this host
# trains at ~8 samples/s: no time for both), open_drawer at 100 demos with PerAct's SE(3)
# augmentation, 1,000 steps (checkpoints 250-1,000), training seed 0: the budget curve with
# augmentation at 100 demos, beside results/cpu-arrivals-arm-ema/100/open_drawer/none/seed0 (the
# same config, demos, seed and budget without it). Policies package: the worktree /tmp/s12 (bc564d6).
set -euo pipefail
cd /work/main
until grep -q "put_item_in_drawer, 50 demos" runs/exp/s12_queue1.log; do sleep 20; done
pkill -f "s12_queue1[.]sh" || true
pkill -f "bimanual.cli.*put_item_in_drawer_50" || true
pkill -f "bimanual.cli ablate" || true
sleep 5
echo "== $(date -u +%H:%M:%S) open_drawer, 100 demos, --augment, 1000 steps"
env PYTHONPATH=/tmp/s12/policies CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS=0 STEPS=1000 \
  EXTRA="--augment" OUT=runs/exp/s12/aug100 WORK=runs/exp/s12/aug100-work \
  ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "== $(date -u +%H:%M:%S) done"
