#!/usr/bin/env bash
set -uo pipefail
cd /work/main; source .venv/bin/activate
while pgrep -f exp5.sh >/dev/null; do sleep 5; done
echo "== $(date +%T) main job jar"
rm -rf outputs/main-jar
/usr/bin/time -v bimanual main-job --out outputs/main-jar --train_task open_jar --train_demos 10 --train_steps 500 --checkpoints 2 > runs/exp/main-jar.log 2>&1
echo "== $(date +%T) AVX2 emulation bench"
ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2 python benchmarks/bench_policy.py --data data/open_drawer_10.h5 --steps 60 --rounds 1 --configs cpu-unet --baseline /tmp/base --skip-extras --out runs/exp/bench_policy_avx2.json > runs/exp/bench_policy_avx2.log 2>&1
echo "== $(date +%T) done"
