#!/usr/bin/env bash
# Installs the project into its Python environment (scripts/env.sh: the active venv / conda env,
# or the repository's .venv): the Rust extension (built by maturin, release profile), the
# learning package and the Python dependencies. uv or pip keeps what is already installed
# (PyTorch is ~5 GB the first time), so reruns are quick.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
if ! command -v cargo >/dev/null; then
  echo "error: a Rust toolchain (cargo) is needed to build the simulator: https://rustup.rs" >&2
  exit 1
fi
# The simulator (Rust extension + gymnasium envs) and, beside it, the learning package
# (policies/, import bimanual_policies), as robomimic sits beside robosuite; both editable.
PACKAGES=(-e ".[learn,dev]" -e "policies[minilm,clip,video,sb3]")
# PyTorch with its CUDA libraries is most of a fresh machine's install (~5 GB). Where the
# environment has none, uv (from the registry) installs everything, about 5x faster than pip
# (`benchmarks/bench_install.sh`: 88 s against 430 s for the same packages on empty caches),
# and its resolver saves most of pip's ~45 s even when every package is in the caches. Where
# the environment already has PyTorch (a .venv that sees the machine's packages), pip below
# reuses it: uv is not used there, because uv does not look at system site-packages and would
# download PyTorch again.
installed=""
if ! "$PY" -c "import torch" 2>/dev/null; then
  if "$PY" -m pip install --disable-pip-version-check -q uv 2>/dev/null; then
    echo "== no PyTorch in $PY's environment: installing with uv"
    if "$(dirname "$PY")/uv" pip install --python "$PY" -q "${PACKAGES[@]}"; then
      installed=uv
    else
      echo "warning: uv could not install the packages; pip will" >&2
    fi
  fi
fi
if [ -z "$installed" ]; then
  "$PY" -m pip install --disable-pip-version-check -q "${PACKAGES[@]}"
fi
"$PY" -c "import bimanual, bimanual_policies; print('bimanual', bimanual.__version__, '+ bimanual_policies', bimanual_policies.__version__, 'installed')"
