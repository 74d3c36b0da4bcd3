"""Every command the README (and the docs written beside it) shows in a fenced code block parses:
each ``bimanual ...`` line goes through the real parser of ``bimanual.cli`` (``build_parser``), with
its arguments, parse only; each ``bash scripts/...`` line names a script that exists; and every
benchmark script a page names exists."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from bimanual.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
PAGES = ("README.md", "docs/install.md", "docs/results.md", "docs/env.md")


def _fenced_lines(text: str) -> list[str]:
    """The lines of the fenced code blocks, with ``\\`` continuations joined."""
    out, inside, pending = [], False, ""
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            inside, pending = not inside, ""
            continue
        if not inside:
            continue
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        out.append((pending + line).strip())
        pending = ""
    return out


def _commands(prefix: str) -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        for line in _fenced_lines((ROOT / page).read_text()):
            if line.startswith(prefix):
                found.append((page, line))
    return found


BIMANUAL = _commands("bimanual ")


def test_the_readme_shows_commands():
    readme = [line for page, line in BIMANUAL if page == "README.md"]
    assert len(readme) >= 4, readme
    assert {shlex.split(line, comments=True)[1] for line in readme} >= {"demos", "eval", "results"}


@pytest.mark.parametrize("page,line", BIMANUAL, ids=[f"{p}:{line[:60]}" for p, line in BIMANUAL])
def test_bimanual_command_parses(page, line):
    argv = shlex.split(line, comments=True)[1:]
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse exits 2 on a bad command line, 0 for --help
        assert e.code == 0, f"{page}: `{line}` does not parse"
        return
    assert args.command == argv[0]


def test_bash_scripts_exist():
    lines = _commands("bash ")
    assert any(line.startswith("bash scripts/run.sh") for _, line in lines)
    assert any(line.startswith("bash scripts/test.sh") for _, line in lines)
    for page, line in lines:
        script = shlex.split(line, comments=True)[1]
        assert (ROOT / script).is_file(), f"{page}: `{line}` names a missing script"


def test_named_benchmark_scripts_exist():
    for page in PAGES:
        for script in set(re.findall(r"\b(benchmarks/[\w/]+\.(?:py|sh))", (ROOT / page).read_text())):
            assert (ROOT / script).is_file(), f"{page} names {script}, which does not exist"


def test_readme_is_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


def test_policies_doc_lists_every_module():
    """docs/policies.md's module table names every module of bimanual_policies."""
    text = (ROOT / "docs/policies.md").read_text()
    listed = set(re.findall(r"^\| `(\w+)` \|", text, re.M))
    modules = {p.stem for p in (ROOT / "policies/bimanual_policies").glob("*.py") if p.stem != "__init__"}
    assert modules <= listed, sorted(modules - listed)
