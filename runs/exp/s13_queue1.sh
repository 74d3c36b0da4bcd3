#!/usr/bin/env bash
# 2026-12-25 (eleventh): a 2-core AMD EPYC with AVX-512 BF16 again (native bfloat16), so runs are
# ~5x cheaper than in the tenth session. Planned before any test result of this session:
# 1. open_drawer at 100 demos with PerAct's SE(3) augmentation, 1,000 steps, training seed 0 (the
#    tenth session's run, cut off by a machine restart at step ~40): beside
#    results/cpu-arrivals-arm-ema/100/open_drawer/none/seed0 (same config, demos, seed, budget).
# 2. put item at 10 demos, 4,000 steps (checkpoints every 1,000; the first is the 1,000-step run's
#    own, no LR schedule), training seeds 0, 1, 2, all three kept whatever they score: every
#    10-demo put item selection at 1,000 steps chose the last acting checkpoint (3 of 3), as the
#    100-demo ones did before 4,000 steps lifted that cell 24 -> 37 %.
# Policies package: the worktree /tmp/s12 (bc564d6, the same policies code as 50bbd99).
set -uo pipefail
cd /work/main
run() { echo "=== $(date -u +%H:%M:%S) $*"; env PYTHONPATH=/tmp/s12/policies "$@" ORACLE=0 CONTROL_TASKS= ABLATION=0 \
  bash scripts/results.sh 2>&1 | grep -v "^INFO\|Loading weights" | tail -12; echo "=== $(date -u +%H:%M:%S) done"; }
run CONFIG=cpu-arrivals-arm-ema DEMOS=100 TASKS=open_drawer SEEDS=0 STEPS=1000 EXTRA="--augment" \
  OUT=runs/exp/s13/aug100 WORK=runs/exp/s13/aug100-work
for s in 0 1 2; do
  run CONFIG=cpu-encoded DEMOS=10 TASKS=put_item_in_drawer SEEDS=$s STEPS=4000 \
    OUT=results/cpu-encoded-4000/10 WORK=runs/results/cpu-encoded-4000/10
done
