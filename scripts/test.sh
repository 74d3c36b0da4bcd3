#!/usr/bin/env bash
# Installs the project and runs the whole test suite: Rust (cargo test) and Python (pytest),
# plus the linters. CI runs exactly this script (.ci/run). Each stage prints the seconds since
# the start, so a slow stage shows.
set -euo pipefail
cd "$(dirname "$0")/.."
stage() { echo "== [${SECONDS} s] $*"; }
stage "install"
bash scripts/install.sh
source scripts/env.sh
stage "cargo fmt --check, cargo clippy -D warnings"
cargo fmt --all -- --check
# The release profile, as the extension that install.sh just built: the proc-macros and build
# scripts it compiled are reused (the dev profile would compile them again, optimised).
cargo clippy --release --workspace --all-targets -- -D warnings
bash scripts/check_features.sh
stage "cargo test (env_core)"
# The release profile again: the extension's compiled dependencies are reused (workspace_hack).
cargo test --release -p env_core
stage "ruff (lint and format)"
"$PY" -m ruff check python_env/python policies tests benchmarks
"$PY" -m ruff format --check python_env/python policies tests benchmarks
stage "pytest (tests/python/test_stub.py checks _native.pyi against the built extension)"
# The suite starts many Python processes (xdist workers, torchrun, the notebook's kernel, CLIs).
# Where PYTHONDONTWRITEBYTECODE is set (this machine, many containers) and the packages came
# without bytecode (uv installs none), each of them compiled PyTorch's and transformers' sources
# again (8.5 s of the quickstart notebook's 29 s). Here Python caches what it compiles, outside
# the source tree, so each module is compiled once per checkout.
unset PYTHONDONTWRITEBYTECODE
export PYTHONPYCACHEPREFIX="$PWD/.pycache"
# One worker per core (pytest-xdist): the Python tests are independent processes' work. The
# slowest tests are listed at the end, so the suite's time can be followed from CI's log.
"$PY" -m pytest -q -n auto --durations=15 tests/python
stage "done"
