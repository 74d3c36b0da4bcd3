#!/usr/bin/env bash
# The project's main job on a fresh machine: install, then run the pipeline at a
# small, honest scale and write a report under outputs/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
source scripts/env.sh
out="${1:-outputs/main}"
bimanual main-job --out "$out"
echo "report: $out"
