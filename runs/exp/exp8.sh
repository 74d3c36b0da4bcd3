#!/usr/bin/env bash
set -uo pipefail
cd /work/main; source .venv/bin/activate
while pgrep -f exp7.sh >/dev/null; do sleep 5; done
echo "== $(date +%T) main job jar 20 demos"
rm -rf outputs/main-jar20
/usr/bin/time -v bimanual main-job --out outputs/main-jar20 --train_task open_jar --train_demos 20 --train_steps 500 --checkpoints 2 > runs/exp/main-jar20.log 2>&1
echo "== $(date +%T) done"
