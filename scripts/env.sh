# Sourced by install.sh, test.sh and run.sh: picks the Python environment every project command
# uses and puts it first on PATH (exports PY).
#   1. an active virtualenv ($VIRTUAL_ENV) or conda env ($CONDA_PREFIX): that one;
#   2. otherwise the repository's own .venv, created on first use. It sees the machine's installed
#      packages (--system-site-packages: a PyTorch already there is reused, not downloaded again)
#      and installs into itself, so a distribution's Python that refuses pip (PEP 668,
#      "externally-managed-environment") is never written to.
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ -n "${VIRTUAL_ENV:-}" ] && [ -x "$VIRTUAL_ENV/bin/python" ]; then
  PY="$VIRTUAL_ENV/bin/python"
elif [ -n "${CONDA_PREFIX:-}" ] && [ -x "$CONDA_PREFIX/bin/python" ]; then
  PY="$CONDA_PREFIX/bin/python"
else
  if [ ! -x "$repo/.venv/bin/python" ]; then
    echo "== creating the project's virtual environment in $repo/.venv"
    if ! python3 -m venv --system-site-packages "$repo/.venv"; then
      rm -rf "$repo/.venv"
      echo "error: python3 -m venv failed; on Debian / Ubuntu: sudo apt install python3-venv" >&2
      exit 1
    fi
  fi
  PY="$repo/.venv/bin/python"
  echo "== using $repo/.venv (for the README's examples: source .venv/bin/activate)"
fi
export PY
export PATH="$(dirname "$PY"):$PATH"
