"""scripts/env.sh, which every README command sources to pick its Python: the active venv, else
the active conda env, else the repository's own .venv (created once, then reused). Run on a copy
of the script in a scratch "repository", with real venvs, so the real one is never touched."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    (tmp_path / "repo" / "scripts").mkdir(parents=True)
    shutil.copy(REPO / "scripts" / "env.sh", tmp_path / "repo" / "scripts" / "env.sh")
    return tmp_path / "repo"


def _source(repo: Path, **env: str) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "CONDA_PREFIX")}
    base.update(env)
    return subprocess.run(
        ["bash", "-c", 'source scripts/env.sh && echo "PY=$PY" && command -v python'],
        cwd=repo,
        env=base,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _py(out: str) -> str:
    return next(line[3:] for line in out.splitlines() if line.startswith("PY="))


def test_an_active_virtualenv_is_used_and_put_first_on_path(repo, tmp_path):
    venv.create(tmp_path / "mine", with_pip=False)
    r = _source(repo, VIRTUAL_ENV=str(tmp_path / "mine"), CONDA_PREFIX=str(tmp_path / "nope"))
    assert r.returncode == 0, r.stderr
    assert _py(r.stdout) == str(tmp_path / "mine" / "bin" / "python")
    assert r.stdout.strip().splitlines()[-1] == str(tmp_path / "mine" / "bin" / "python")
    assert not (repo / ".venv").exists()


def test_an_active_conda_env_is_used(repo, tmp_path):
    venv.create(tmp_path / "conda", with_pip=False)  # a prefix with bin/python, as conda's
    r = _source(repo, CONDA_PREFIX=str(tmp_path / "conda"))
    assert r.returncode == 0, r.stderr
    assert _py(r.stdout) == str(tmp_path / "conda" / "bin" / "python")
    assert not (repo / ".venv").exists()


def test_without_an_env_the_repository_venv_is_created_once_then_reused(repo, tmp_path):
    # python3 on PATH is this interpreter (the suite may run from a venv of its own).
    bindir = tmp_path / "bin"
    bindir.mkdir()
    (bindir / "python3").symlink_to(sys.executable)
    path = f"{bindir}:{os.environ['PATH']}"
    first = _source(repo, PATH=path)
    assert first.returncode == 0, first.stderr
    assert "creating the project's virtual environment" in first.stdout
    assert _py(first.stdout) == str(repo / ".venv" / "bin" / "python")
    cfg = (repo / ".venv" / "pyvenv.cfg").read_text()
    assert "include-system-site-packages = true" in cfg  # a machine's PyTorch is reused
    again = _source(repo, PATH=path)
    assert again.returncode == 0 and "creating" not in again.stdout
    assert _py(again.stdout) == str(repo / ".venv" / "bin" / "python")
    assert "source .venv/bin/activate" in again.stdout  # it says how the README's examples use it


def test_a_python_that_cannot_make_a_venv_is_a_clear_error_and_leaves_nothing(repo, tmp_path):
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake = bindir / "python3"
    fake.write_text("#!/bin/sh\necho 'No module named venv' >&2\nexit 1\n")
    fake.chmod(0o755)
    r = _source(repo, PATH=f"{bindir}:/usr/bin:/bin")
    assert r.returncode == 1
    assert "python3 -m venv failed" in r.stderr and "python3-venv" in r.stderr
    assert not (repo / ".venv").exists()
