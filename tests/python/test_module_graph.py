"""The command lines sit on top: no module of either package imports a CLI, and the modules
(package ``__init__`` files aside) import each other without cycles, counting imports inside
functions too."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {
    "bimanual": ROOT / "python_env/python/bimanual",
    "bimanual_policies": ROOT / "policies/bimanual_policies",
}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg, folder in PACKAGES.items():
        for p in folder.rglob("*.py"):
            rel = p.relative_to(folder).with_suffix("")
            parts = [pkg, *rel.parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != name and not path.name == "__init__.py" and t not in PACKAGES:
                    deps.add(t)
        graph[name] = deps
    return graph


def test_no_module_imports_a_command_line():
    graph = _graph()
    clis = {"bimanual.cli", "bimanual_policies.cli"}
    offenders = sorted(m for m, deps in graph.items() if deps & clis and m not in clis)
    assert not offenders, offenders


def test_no_import_cycles():
    graph = _graph()
    cycles, state = [], {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d) :] + [d])
            elif d not in state:
                visit(d, [*stack, d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


def _imported_names(path: Path) -> set[str]:
    """Every module ``path`` imports, in functions too, and every ``importlib.import_module`` /
    ``__import__`` of a string constant."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if fname in ("import_module", "__import__") and isinstance(node.args[0].value, str):
                names.add(node.args[0].value)
    return names


def test_the_simulator_never_imports_the_learning_package():
    """One direction: ``bimanual_policies`` builds on ``bimanual``; nothing under python_env/python
    imports ``bimanual_policies`` (the ``bimanual`` command finds its commands through entry points)."""
    sources = sorted((ROOT / "python_env/python").rglob("*.py"))
    assert len(sources) > 10
    offenders = {
        str(p.relative_to(ROOT)): sorted(
            n for n in _imported_names(p) if n.split(".")[0] == "bimanual_policies"
        )
        for p in sources
    }
    assert not {k: v for k, v in offenders.items() if v}


def test_package_import_graph():
    """The package-level graph: the learning package imports the simulator, never the reverse."""
    graph = _graph()
    arrows = {(a.split(".")[0], b.split(".")[0]) for a, deps in graph.items() for b in deps}
    assert {(a, b) for a, b in arrows if a != b} == {("bimanual_policies", "bimanual")}
