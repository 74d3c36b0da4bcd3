"""``_native.pyi`` against the built extension: what ``mypy.stubtest`` checks that matters here, in
a second instead of mypy's ~100 s over numpy's stubs (the test command's slowest check before).

* every public name of the extension is in the stub, and every stubbed name exists;
* functions and methods: the same parameters, in the same order, with the same kinds
  (positional, keyword-only) and the same defaults, as PyO3's text signatures say;
* classes: the same public methods and properties; exceptions derive from what the stub says;
* constants: the runtime value has the stub's type (``int``, ``float``, ``str``, and ``list`` /
  ``tuple`` / ``dict`` of those, recursively).

The full ``python -m mypy.stubtest bimanual._native`` still passes and stays in the README's
development commands.
"""

from __future__ import annotations

import ast
import builtins
import inspect
from pathlib import Path
from typing import Any

import pytest

from bimanual import _native

STUB = Path(_native.__file__).with_name("_native.pyi")
TREE = ast.parse(STUB.read_text())


def _public(names) -> set[str]:
    return {n for n in names if not n.startswith("_") or n == "__version__"}


def _stub_members(body: list[ast.stmt]) -> dict[str, ast.AST]:
    out: dict[str, ast.AST] = {}
    for node in body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
    return out


MODULE = _stub_members(TREE.body)


def _params(fn: ast.FunctionDef, method: bool) -> list[tuple[str, str, str | None]]:
    """(name, kind, default source) of a stubbed function, ``self`` / ``cls`` left out."""
    a = fn.args
    positional = a.posonlyargs + a.args
    defaults = [None] * (len(positional) - len(a.defaults)) + [ast.unparse(d) for d in a.defaults]
    out = [
        (p.arg, "positional", d)
        for p, d in zip(positional, defaults, strict=True)
        if not (method and p is positional[0])
    ]
    if a.vararg:
        out.append((a.vararg.arg, "var_positional", None))
    for p, d in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        out.append((p.arg, "keyword_only", None if d is None else ast.unparse(d)))
    if a.kwarg:
        out.append((a.kwarg.arg, "var_keyword", None))
    return out


def _runtime_params(obj: Any) -> list[tuple[str, str, str | None]] | None:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None  # no text signature (e.g. PyO3's ``__new__`` of some classes)
    kinds = {
        inspect.Parameter.POSITIONAL_ONLY: "positional",
        inspect.Parameter.POSITIONAL_OR_KEYWORD: "positional",
        inspect.Parameter.VAR_POSITIONAL: "var_positional",
        inspect.Parameter.KEYWORD_ONLY: "keyword_only",
        inspect.Parameter.VAR_KEYWORD: "var_keyword",
    }
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls", "$self", "$cls"):
            continue
        default = None if p.default is inspect.Parameter.empty else repr(p.default)
        out.append((p.name, kinds[p.kind], default))
    return out


def _check_function(where: str, stub: ast.FunctionDef, obj: Any, method: bool) -> None:
    runtime = _runtime_params(obj)
    if runtime is None:
        return
    expected = _params(stub, method)
    assert [(n, k) for n, k, _ in runtime] == [(n, k) for n, k, _ in expected], (
        f"{where}: the extension takes {runtime}, the stub says {expected}"
    )
    for (name, _, got), (_, _, want) in zip(runtime, expected, strict=True):
        if want not in (None, "..."):
            assert got == want, f"{where}({name}): default {got} in the extension, {want} in the stub"


def _matches(value: Any, annotation: ast.expr) -> bool:
    text = ast.unparse(annotation)
    if text in ("Any", "object"):
        return True
    simple = {"int": int, "float": float, "str": str, "bool": bool}
    if text in simple:
        return isinstance(value, simple[text]) and not (text == "int" and isinstance(value, bool))
    if isinstance(annotation, ast.Subscript) and isinstance(annotation.value, ast.Name):
        outer, inner = annotation.value.id, annotation.slice
        args = list(inner.elts) if isinstance(inner, ast.Tuple) else [inner]
        if outer == "list":
            return isinstance(value, list) and all(_matches(v, args[0]) for v in value)
        if outer == "tuple":
            if len(args) == 2 and ast.unparse(args[1]) == "...":
                return isinstance(value, tuple) and all(_matches(v, args[0]) for v in value)
            return (
                isinstance(value, tuple)
                and len(value) == len(args)
                and all(_matches(v, a) for v, a in zip(value, args, strict=True))
            )
        if outer == "dict":
            return isinstance(value, dict) and all(
                _matches(k, args[0]) and _matches(v, args[1]) for k, v in value.items()
            )
    raise AssertionError(f"the test cannot check the annotation {text}; extend _matches")


def test_every_public_name_is_stubbed_and_every_stubbed_name_exists():
    runtime = _public(n for n in dir(_native) if not inspect.ismodule(getattr(_native, n)))
    stubbed = _public(n for n in MODULE if n != "__all__")
    assert runtime - stubbed == set(), f"in the extension, missing from _native.pyi: {runtime - stubbed}"
    assert stubbed - runtime == set(), f"in _native.pyi, missing from the extension: {stubbed - runtime}"
    declared = next(
        ast.literal_eval(n.value)
        for n in TREE.body
        if isinstance(n, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in n.targets)
    )
    if hasattr(_native, "__all__"):
        assert set(declared) == set(_native.__all__), "the stub's __all__ differs from the extension's"
    assert set(declared) <= runtime, f"__all__ names what the extension lacks: {set(declared) - runtime}"


@pytest.mark.parametrize("name", sorted(n for n, s in MODULE.items() if isinstance(s, ast.FunctionDef)))
def test_function_signatures_match(name):
    _check_function(name, MODULE[name], getattr(_native, name), method=False)


@pytest.mark.parametrize("name", sorted(n for n, s in MODULE.items() if isinstance(s, ast.AnnAssign)))
def test_constants_have_the_stubbed_type(name):
    value = getattr(_native, name)
    assert _matches(value, MODULE[name].annotation), (
        f"{name} = {value!r} does not match {ast.unparse(MODULE[name].annotation)}"
    )


@pytest.mark.parametrize("name", sorted(n for n, s in MODULE.items() if isinstance(s, ast.ClassDef)))
def test_classes_match(name):
    stub: ast.ClassDef = MODULE[name]
    cls = getattr(_native, name)
    assert inspect.isclass(cls), f"{name} is not a class in the extension"
    for base in stub.bases:
        base_cls = getattr(builtins, ast.unparse(base), None)
        if base_cls is not None:
            assert issubclass(cls, base_cls), f"{name} does not derive from {ast.unparse(base)}"
    members = _stub_members(stub.body)
    runtime = _public(n for n in vars(cls) if not n.startswith("__") or n in ("__new__", "__init__"))
    runtime |= {"__new__"} & set(vars(cls)) & set(members)
    stubbed = _public(n for n in members if not n.startswith("__"))
    runtime_public = {n for n in runtime if not n.startswith("__")}
    assert runtime_public - stubbed == set(), f"{name}: not in the stub: {runtime_public - stubbed}"
    assert stubbed - runtime_public == set(), f"{name}: not in the extension: {stubbed - runtime_public}"
    for member, node in members.items():
        if not isinstance(node, ast.FunctionDef):
            continue
        decorators = {ast.unparse(d) for d in node.decorator_list}
        attr = inspect.getattr_static(cls, member, None)
        if "property" in decorators:
            assert isinstance(attr, property) or type(attr).__name__ == "getset_descriptor", (
                f"{name}.{member} is stubbed as a property but is {type(attr).__name__}"
            )
            continue
        if member.startswith("__") and member not in ("__new__", "__init__", "__reduce__"):
            continue
        if attr is None and member not in ("__new__", "__init__"):
            continue
        # PyO3 gives the constructor's signature to the class itself.
        target = cls if member in ("__new__", "__init__") else getattr(cls, member)
        is_static = "staticmethod" in decorators or isinstance(attr, staticmethod)
        _check_function(f"{name}.{member}", node, target, method=not is_static)
