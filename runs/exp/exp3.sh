#!/usr/bin/env bash
# After exp2: the main job as a user runs it (timed), then the speed benchmark (old build vs new).
set -uo pipefail
cd /work/main; source .venv/bin/activate
while pgrep -f exp2.sh >/dev/null; do sleep 10; done
echo "== $(date +%T) main job (train_demos ${DEMOS:-20})"
rm -rf outputs/main-trial
/usr/bin/time -v bimanual main-job --out outputs/main-trial --train_demos ${DEMOS:-20} > runs/exp/main-trial.log 2>&1
echo "== $(date +%T) main job done"
