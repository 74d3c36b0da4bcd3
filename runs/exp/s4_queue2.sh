#!/usr/bin/env bash
# Session 2026-12-24 (second), after s4_queue.sh: demos recorded through the policies' action
# encoding (the expert's moving targets at voxel centres of the 50^3 crop and 5-degree bins;
# /tmp/rec_q.py, kept as runs/exp/s4_record_encoded.py), so that the states the demos show after a move are the ones a
# policy reaches when its move is right. 10 demos, training seed 0, selection on validation seed 43.
set -uo pipefail
cd "$(dirname "$0")/../.."
source scripts/env.sh
while pgrep -f "s4_queue[.]sh|scripts/results[.]sh" >/dev/null; do sleep 15; done
cell() {  # task extra-switches... ; OUT/WORK from the caller
  local t=$1; shift
  echo "=== $(date -u +%H:%M:%S) $t $*"
  "$PY" -m bimanual.cli ablate --task "$t" --data "data/q_${t}_10.h5" --val-data "data/q_${t}_val5.h5" \
    --heads 0 --dinov2 random-init --config cpu --steps 1000 --checkpoint-every 250 --val-every 250 --seed 0 \
    --val-episodes 10 --episodes 25 --test-seeds 88 89 90 91 --workers 2 --work "$WORK" --out "$OUT" --no-progress "$@"
  echo "=== $(date -u +%H:%M:%S) done rc=$?"
}
OUT=runs/exp/s4/encoded-repeats-stay-acting/10 WORK=runs/exp/s4/encoded-repeats-stay-acting-work cell hand_over_item --repeats drop --stay-class --stay-roles acting
OUT=runs/exp/s4/encoded/10 WORK=runs/exp/s4/encoded-work cell open_drawer
OUT=runs/exp/s4/encoded-repeats-stay-acting/10 WORK=runs/exp/s4/encoded-repeats-stay-acting-work cell put_item_in_drawer --repeats drop --stay-class --stay-roles acting
echo "=== $(date -u +%H:%M:%S) open_jar scripted baseline (results/cpu/10)"
TASKS=open_jar ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "=== $(date -u +%H:%M:%S) done rc=$?"
OUT=runs/exp/s4/encoded/10 WORK=runs/exp/s4/encoded-work cell open_jar
# (stopped after the open_drawer cell: the rest moved to s4_queue3.sh)
