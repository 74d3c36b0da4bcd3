#!/usr/bin/env bash
# Session 2026-12-24 (second), after s4_queue2.sh's first two cells: hand_over_item with encoded
# demos + repeats dropped + the receiving hand's stay class scored 48/100 (validation 8/10). The
# same recipe on the other tasks, the attribution on hand_over_item, and the scripted open_jar
# baseline of the `cpu` config at 10 demos.
set -uo pipefail
cd "$(dirname "$0")/../.."
source scripts/env.sh
while pgrep -f "s4_queue2[.]sh|scripts/results[.]sh|bimanual.cli ablate" >/dev/null; do sleep 15; done
cell() {  # task extra-switches... ; OUT/WORK from the caller
  local t=$1; shift
  echo "=== $(date -u +%H:%M:%S) $t $*"
  "$PY" -m bimanual.cli ablate --task "$t" --data "data/q_${t}_10.h5" --val-data "data/q_${t}_val5.h5" \
    --heads 0 --dinov2 random-init --config cpu --steps 1000 --checkpoint-every 250 --val-every 250 --seed 0 \
    --val-episodes 10 --episodes 25 --test-seeds 88 89 90 91 --workers 2 --work "$WORK" --out "$OUT" --no-progress "$@"
  echo "=== $(date -u +%H:%M:%S) done rc=$?"
}
R=(--repeats drop --stay-class --stay-roles acting)
OUT=runs/exp/s4/encoded-repeats-stay-acting/10 WORK=runs/exp/s4/encoded-repeats-stay-acting-work cell put_item_in_drawer "${R[@]}"
OUT=runs/exp/s4/encoded-repeats-stay-acting/10 WORK=runs/exp/s4/encoded-repeats-stay-acting-work cell open_drawer "${R[@]}"
OUT=runs/exp/s4/encoded-repeats-stay-acting/10 WORK=runs/exp/s4/encoded-repeats-stay-acting-work cell open_jar "${R[@]}"
OUT=runs/exp/s4/encoded-stay-acting/10 WORK=runs/exp/s4/encoded-stay-acting-work cell hand_over_item --stay-class --stay-roles acting
echo "=== $(date -u +%H:%M:%S) open_jar scripted baseline (results/cpu/10)"
TASKS=open_jar ORACLE=0 CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "=== $(date -u +%H:%M:%S) done rc=$?"
# (stopped at 06:16 during the put_item_in_drawer cell: the rest run under the cpu-encoded config, s4_queue4.sh)
