#!/usr/bin/env bash
# The fresh-machine install of the heavy Python dependencies, pip against uv: two new venvs from
# the same Python, each with an empty package cache, installing the same packages from the
# registry. Prints the seconds of each. It downloads PyTorch twice (~5 GB each) into a scratch
# folder it removes at the end.
#
#   bash benchmarks/bench_install.sh [PYTHON]     # default: python3
set -euo pipefail
py=${1:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
pkgs=("torch>=2.2" "transformers>=4.40" "safetensors>=0.4" gymnasium h5py numpy matplotlib imageio tqdm)
"$py" -m venv "$work/pip" && "$py" -m venv "$work/uv"
"$work/uv/bin/python" -m pip install -q uv
t0=$(date +%s.%N)
PIP_CACHE_DIR="$work/pip-cache" "$work/pip/bin/python" -m pip install -q "${pkgs[@]}"
t1=$(date +%s.%N)
UV_CACHE_DIR="$work/uv-cache" "$work/uv/bin/uv" pip install -q --python "$work/uv/bin/python" "${pkgs[@]}"
t2=$(date +%s.%N)
"$work/pip/bin/python" -c "import torch; print('pip: torch', torch.__version__)"
"$work/uv/bin/python" -c "import torch; print('uv:  torch', torch.__version__)"
echo "pip $(echo "$t1 - $t0" | bc) s, uv $(echo "$t2 - $t1" | bc) s ($("$py" --version))"
