#!/usr/bin/env bash
# The main job as a user runs it (timed), then the speed benchmark: the session's first build
# (09af444, a worktree at /tmp/base) against this one, alternating, and the AVX2 emulation.
set -uo pipefail
cd /work/main; source .venv/bin/activate
echo "== $(date +%T) main job"
rm -rf outputs/main-trial
/usr/bin/time -v bimanual main-job --out outputs/main-trial > runs/exp/main-trial.log 2>&1
echo "== $(date +%T) bench"
python benchmarks/bench_policy.py --data data/open_drawer_10.h5 --steps 60 --rounds 2 --configs cpu-unet cpu cpu-encoder --baseline /tmp/base --out runs/exp/bench_policy.json > runs/exp/bench_policy.log 2>&1
echo "== $(date +%T) done"
