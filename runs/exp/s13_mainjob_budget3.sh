#!/usr/bin/env bash
# After s13_mainjob_budget2.sh: the 30-demo, 200-step budget at training seeds 1 and 2 (validation
# only, seed 43, 20 episodes, the last checkpoint), so that a main-job budget is not chosen on one
# training seed.
set -uo pipefail
cd /work/main
PY=.venv/bin/python
W=runs/exp/s13/mainjob_budget
D30=$W/open_jar_30.h5
while pgrep -f "s13_mainjob_budget2.sh" > /dev/null; do sleep 10; done
for seed in 1 2; do
  name=b8_s200_d30_seed$seed
  echo "=== $(date -u +%H:%M:%S) $name"
  [ -f $W/$name/log.csv ] || $PY -m bimanual.cli train --config cpu --data $D30 --out $W/$name --batch-size 8 \
    --steps 200 --checkpoint-every 200 --val-every 0 --log-every 20 --seed $seed --no-progress 2>&1 | grep -v "^INFO\|skipped" | tail -1
  $PY -m bimanual.cli eval --run $W/$name --task open_jar --episodes 20 --seed 43 --step 200 --workers 2 \
    --out $W/$name/val43_step200 --no-progress 2>&1 | grep -i "success" | tail -1
done
echo "=== $(date -u +%H:%M:%S) done"
