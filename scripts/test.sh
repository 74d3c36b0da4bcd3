#!/usr/bin/env bash
# Installs the project and runs the whole test suite: Rust (cargo test) and Python (pytest),
# plus the linter. CI runs exactly this script (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
source scripts/env.sh
echo "== cargo fmt --check, cargo clippy -D warnings"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
bash scripts/check_features.sh
echo "== cargo test (env_core)"
# The release profile, as the extension that install.sh just built: the dependencies compile once.
cargo test --release -p env_core
echo "== ruff (lint and format)"
"$PY" -m ruff check python_env/python policies tests benchmarks
"$PY" -m ruff format --check python_env/python policies tests benchmarks
echo "== stubtest: _native.pyi against the built extension"
"$PY" -m mypy.stubtest bimanual._native
echo "== pytest"
# One worker per core (pytest-xdist): the Python tests are independent processes' work.
"$PY" -m pytest -q -n auto tests/python
