"""The quickstart notebook runs top to bottom (small settings), and library code leaves
matplotlib's global backend alone (a notebook's inline plots keep working after our imports)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_library_code_never_sets_the_matplotlib_backend():
    offenders = [
        f"{p.relative_to(ROOT)}:{i}"
        for folder in ("python_env/python", "policies")
        for p in (ROOT / folder).rglob("*.py")
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if re.search(r"matplotlib\.use\(|import matplotlib\.pyplot|from matplotlib import pyplot", line)
    ]
    assert not offenders, offenders


def test_quickstart_notebook_runs(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    pytest.importorskip("bimanual_policies")
    monkeypatch.setenv("QUICKSTART_DEMOS", "2")
    monkeypatch.setenv("QUICKSTART_STEPS", "4")
    monkeypatch.setenv("QUICKSTART_EPISODES", "2")
    monkeypatch.setenv("QUICKSTART_DIR", str(tmp_path / "work"))
    nb = nbformat.read(ROOT / "notebooks" / "quickstart.ipynb", as_version=4)
    nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    out = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "expert: 2/2" in out and "policy: " in out
    assert (tmp_path / "work" / "eval_policy" / "episodes.jsonl").is_file()
    images = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert images >= 3  # the observation, the loss curves and the success plot
