#!/usr/bin/env bash
# Session 2026-12-24: the demos curve (open_drawer 10/25/50/100) and the 100-demo column, config
# cpu (bfloat16 on this AVX-512-BF16 EPYC), 1,000 steps, training seed 0, test seeds 88-91.
set -uo pipefail
cd "$(dirname "$0")/../.."
export ORACLE=0 CONTROL_TASKS= ABLATION=0 CONFIG=cpu
run() { echo "=== $(date -u +%H:%M:%S) DEMOS=$1 TASKS=$2"; DEMOS=$1 TASKS=$2 bash scripts/results.sh; echo "=== $(date -u +%H:%M:%S) done rc=$?"; }
run 100 open_drawer
run 100 put_item_in_drawer
run 10 open_drawer
run 100 hand_over_item
run 100 open_jar
run 25 open_drawer
run 50 open_drawer
echo "=== $(date -u +%H:%M:%S) re-test under hold=commanded"; PATH="$PWD/.venv/bin:$PATH" .venv/bin/python runs/exp/s3_retest.py; echo "=== $(date -u +%H:%M:%S) done rc=$?"
