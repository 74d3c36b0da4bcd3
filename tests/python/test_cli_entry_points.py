"""The ``bimanual`` command finds the learning package's commands through the ``bimanual.commands``
entry points, and without the learning package it lists only its own commands and says how to get
the others. The hidden runs are subprocesses whose ``sitecustomize`` blocks every import of
``bimanual_policies`` (a meta-path finder) and, in one variant, also drops its entry points."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import pytest

from bimanual import cli

ROOT = Path(__file__).resolve().parents[2]
OWN = {"scripted-motion", "demos", "merge", "replay", "viz"}

SITECUSTOMIZE = """
import importlib.abc
import importlib.metadata
import sys

FILTER_ENTRY_POINTS = {filter_eps}


class HideLearningPackage(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "bimanual_policies" or name.startswith("bimanual_policies."):
            raise ModuleNotFoundError(f"No module named {{name!r}} (hidden by the test)", name=name)
        return None


sys.meta_path.insert(0, HideLearningPackage())

if FILTER_ENTRY_POINTS:
    _entry_points = importlib.metadata.entry_points

    def entry_points(**params):
        eps = _entry_points(**params)
        return importlib.metadata.EntryPoints(e for e in eps if not e.value.startswith("bimanual_policies"))

    importlib.metadata.entry_points = entry_points
"""


def _run(args: list[str], hide: str | None, tmp_path: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if hide is not None:
        site = tmp_path / "site"
        site.mkdir(exist_ok=True)
        (site / "sitecustomize.py").write_text(SITECUSTOMIZE.format(filter_eps=hide == "filtered"))
        env["PYTHONPATH"] = os.pathsep.join([str(site), *filter(None, [env.get("PYTHONPATH")])])
    code = textwrap.dedent(
        f"""
        import sys
        import bimanual
        from bimanual.cli import main
        try:
            rc = main(sys.argv[1:])
        except SystemExit as e:
            rc = e.code
        if {hide is not None}:
            assert "bimanual_policies" not in sys.modules, "the learning package was imported"
        sys.exit(rc)
        """
    )
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )


def _listed(help_text: str) -> set[str]:
    """The sub-commands in the usage line's ``{a,b,...}``."""
    m = re.search(r"\{([a-z,-]+)\}", help_text)
    assert m, help_text
    return set(m.group(1).split(","))


@pytest.mark.parametrize("hide", ["blocked", "filtered"])
def test_without_the_learning_package_only_the_simulator_commands(tmp_path, hide):
    """``blocked``: the entry points are there but cannot be imported; ``filtered``: they are gone too."""
    r = _run(["--help"], hide, tmp_path)
    assert r.returncode == 0, r.stderr
    assert _listed(r.stdout) == OWN
    assert "pip install -e policies" in r.stdout and "bash scripts/install.sh" in r.stdout
    for name in ("train", "main-job"):
        r = _run([name, "--data", "x.h5", "--out", "runs/x"], hide, tmp_path)
        assert r.returncode == 2, (name, r.stdout, r.stderr)
        assert f"'bimanual {name}' comes with the learning package" in r.stderr
        assert "pip install -e policies" in r.stderr
    # the simulator's own commands still work
    r = _run(["replay", "--help"], hide, tmp_path)
    assert r.returncode == 0 and "--demo" in r.stdout


def test_the_learning_commands_come_from_entry_points(tmp_path):
    declared = {e.name: e.value for e in metadata.entry_points(group=cli.ENTRY_POINT_GROUP)}
    for name in cli.LEARNING_COMMANDS:
        assert declared.get(name, "").startswith("bimanual_policies."), (name, declared)
    r = _run(["--help"], None, tmp_path)
    assert r.returncode == 0, r.stderr
    assert _listed(r.stdout) == OWN | set(cli.LEARNING_COMMANDS)
    assert "Not installed" not in r.stdout
    r = _run(["main-job", "--help"], None, tmp_path)
    assert r.returncode == 0 and "--train_task" in r.stdout and "--eval_episodes" in r.stdout
    r = _run(["train", "--help"], None, tmp_path)
    assert r.returncode == 0 and "--data" in r.stdout and "--config" in r.stdout


def test_entry_points_match_the_learning_package_commands():
    """policies/pyproject.toml declares every command of ``bimanual_policies.cli.COMMANDS``, and each
    entry point loads to the same (help, add_arguments, run)."""
    from bimanual_policies.cli import COMMANDS

    eps = {e.name: e for e in metadata.entry_points(group=cli.ENTRY_POINT_GROUP)}
    assert set(COMMANDS) <= set(eps)
    for name, command in COMMANDS.items():
        assert tuple(eps[name].load()) == tuple(command)
    text = (ROOT / "policies/pyproject.toml").read_text()
    assert '[project.entry-points."bimanual.commands"]' in text
    for name in COMMANDS:
        assert re.search(rf"^{re.escape(name)} = \"bimanual_policies\.", text, re.M), name


def test_simulator_command_names_win(monkeypatch):
    """An entry point may not replace one of the simulator's own commands."""

    class FakeEntryPoint:
        name, value = "demos", "elsewhere:X"

        def load(self):  # pragma: no cover - must not be called
            raise AssertionError("loaded")

    monkeypatch.setattr(cli.metadata, "entry_points", lambda **kw: [FakeEntryPoint()])
    assert cli.plugin_commands() == {}
