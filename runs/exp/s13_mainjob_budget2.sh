#!/usr/bin/env bash
# The rest of s13_mainjob_budget.sh, reordered once its first run was under way: on an AVX2-only
# CPU, 100 demos alone cost ~4 min before training starts (recording 164 s, loading 67 s; tenth
# session), so the variants that could fit 12 minutes there use 30 demos. Same protocol.
set -uo pipefail
cd /work/main
PY=.venv/bin/python
W=runs/exp/s13/mainjob_budget
D100=$W/open_jar_100.h5 D30=$W/open_jar_30.h5
while pgrep -f "bimanual.cli train --config cpu --data $D100" > /dev/null; do sleep 10; done
ev() { $PY -m bimanual.cli eval --run $W/$1 --task open_jar --episodes 20 --seed 43 --step $2 --workers 2 \
      --out $W/$1/val43_step$2 --no-progress 2>&1 | grep -i "success" | tail -1; }
go() {  # name data batch steps
  local name=$1 data=$2 b=$3 n=$4
  echo "=== $(date -u +%H:%M:%S) $name: $data batch $b steps $n"
  [ -f $W/$name/checkpoints/step_$(printf %06d $n)/acting.safetensors ] || [ -f $W/$name/log.csv ] || $PY -m bimanual.cli train --config cpu --data $data --out $W/$name --batch-size $b \
    --steps $n --checkpoint-every $((n / 2)) --val-every 0 --log-every 20 --seed 0 --no-progress 2>&1 | grep -v "^INFO\|skipped" | tail -2
  tail -1 $W/$name/log.csv | cut -d, -f1,2
  for s in $((n / 2)) $n; do ev $name $s; done
}
echo "=== $(date -u +%H:%M:%S) b8_s200_d100 (trained by s13_mainjob_budget.sh)"
ev b8_s200_d100 200
go b8_s200_d30 $D30 8 200
go b4_s400_d30 $D30 4 400
echo "=== $(date -u +%H:%M:%S) done"
