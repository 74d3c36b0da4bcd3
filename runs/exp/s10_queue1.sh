#!/usr/bin/env bash
# Session 2026-12-24 (eighth): (1) the 100-demo open_drawer cell's three training seeds as one
# policy (`bimanual ensemble`), 50 validation episodes of seed 43, then the 100 test episodes;
# (2) put item's 100-demo cell (cpu-encoded) training seeds 1 and 2 (seed 0 exists); (3) their
# ensemble, validation then test. The training runs use the code of cb9af6d (worktree /tmp/base):
# the same computation as seed 0's, and a config.json without the later unet_memory_format key;
# at 23:35, during seed 1's training, /tmp/base got ca3df1f cherry-picked (inference only: faster
# selection and test episodes, the training path unchanged).
set -uo pipefail
cd "$(dirname "$0")/../.."
ens() {  # ens TASK CONFIG
  local t=$1 c=$2 e=results/$2/100/$1/none/ensemble
  [ -d "$e" ] || .venv/bin/python -m bimanual.cli ensemble --runs results/$c/100/$t/none/seed{0,1,2} --out "$e"
  echo "=== $(date -u +%H:%M:%S) $t 100-demo ensemble validation"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seed 43 --episodes 50 --workers 2 \
    --out "runs/exp/s10/val50/ens-${t}100" --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -1
  echo "=== $(date -u +%H:%M:%S) $t 100-demo ensemble test"
  .venv/bin/python -m bimanual.cli eval --run "$e" --task "$t" --seeds 88 89 90 91 --episodes 25 --workers 2 \
    --no-progress 2>&1 | grep -v "^INFO\|Loading" | tail -5
}
ens open_drawer cpu-arrivals-arm-ema
echo "=== $(date -u +%H:%M:%S) put item 100 demos, seeds 1 2"
PYTHONPATH=/tmp/base/policies CONFIG=cpu-encoded DEMOS=100 TASKS=put_item_in_drawer SEEDS="1 2" ORACLE=0 \
  CONTROL_TASKS= ABLATION=0 bash scripts/results.sh 2>&1 | grep -v "^INFO" | tail -20
ens put_item_in_drawer cpu-encoded
echo "=== $(date -u +%H:%M:%S) done"
