#!/usr/bin/env bash
# Session 2026-12-24 (second), last: the ORACLE setting of cpu-encoded's hand_over_item cell, seed 0
# (the none setting is reused from results/).
set -uo pipefail
cd "$(dirname "$0")/../.."
echo "=== $(date -u +%H:%M:%S) start"
CONFIG=cpu-encoded DEMOS=10 TASKS=hand_over_item CONTROL_TASKS= ABLATION=0 bash scripts/results.sh
echo "=== $(date -u +%H:%M:%S) done rc=$?"
