#!/usr/bin/env bash
# 2026-12-25 (eleventh): which main-job training budget could fit a 2-core CPU without native
# bfloat16 (AVX2 only: ~2.1 s a training step of batch 8, tenth session)? Learning is measured
# here (bfloat16, faster); choices on validation episodes only (seed 43, 20 episodes), never on a
# test seed. open_jar, config cpu, training seed 0, demos from seed 0 (the main job's).
set -uo pipefail
cd /work/main
PY=.venv/bin/python
W=runs/exp/s13/mainjob_budget
mkdir -p $W
D100=$W/open_jar_100.h5 D30=$W/open_jar_30.h5
[ -f $D100 ] || $PY -m bimanual.cli demos --task open_jar --episodes 100 --seed 0 --out $D100 --no-progress
[ -f $D30 ] || $PY -m bimanual.cli demos --task open_jar --episodes 30 --seed 0 --out $D30 --no-progress
go() {  # name data batch steps
  local name=$1 data=$2 b=$3 n=$4
  echo "=== $(date -u +%H:%M:%S) $name: $data batch $b steps $n"
  [ -f $W/$name/log.csv ] || $PY -m bimanual.cli train --config cpu --data $data --out $W/$name --batch-size $b \
    --steps $n --checkpoint-every $((n / 2)) --val-every 0 --log-every 20 --seed 0 --no-progress 2>&1 | grep -v "^INFO\|skipped" | tail -2
  tail -1 $W/$name/log.csv | cut -d, -f1,2
  for s in $((n / 2)) $n; do
    $PY -m bimanual.cli eval --run $W/$name --task open_jar --episodes 20 --seed 43 --step $s --workers 2 \
      --out $W/$name/val43_step$s --no-progress 2>&1 | grep -i "success" | tail -1
  done
}
go b8_s200_d100 $D100 8 200
go b4_s400_d100 $D100 4 400
go b8_s200_d30 $D30 8 200
echo "=== $(date -u +%H:%M:%S) done"
