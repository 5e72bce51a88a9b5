"""The type stubs (_viscera.pyi) match the module: the same public names, the same
members per class, and the same parameter names and defaults where the runtime
exposes a signature."""

import ast
import inspect
from pathlib import Path

import viscera
from viscera import _viscera

STUB = Path(viscera.__file__).with_name("_viscera.pyi")
DUNDERS = {"__len__", "__getitem__"}


def stub_tree():
    tree = ast.parse(STUB.read_text())
    top = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            top[node.target.id] = node
    return top


def public(name):
    return not name.startswith("_") or name == "__version__"


def test_every_stub_name_is_in_the_module_and_back():
    stub = {n for n in stub_tree() if public(n)}
    module = {n for n in dir(_viscera) if public(n)}
    assert stub == module, (sorted(stub - module), sorted(module - stub))
    assert set(viscera.__all__) == module


def class_members(node):
    out = {}
    for item in node.body:
        if isinstance(item, ast.FunctionDef):
            out[item.name] = item
        elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
            out[item.target.id] = item
    return out


def params(fn):
    """(name, has default) of each parameter, self and ** / * markers aside."""
    a = fn.args
    pos = a.posonlyargs + a.args
    defaults = [False] * (len(pos) - len(a.defaults)) + [True] * len(a.defaults)
    out = [(p.arg, d) for p, d in zip(pos, defaults)]
    out += [(p.arg, d is not None) for p, d in zip(a.kwonlyargs, a.kw_defaults)]
    if a.vararg:
        out.append(("*" + a.vararg.arg, False))
    if a.kwarg:
        out.append(("**" + a.kwarg.arg, False))
    return [p for p in out if p[0] != "self"]


def runtime_params(obj):
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls", "$self", "$cls"):
            continue
        if p.kind is p.VAR_POSITIONAL:
            out.append(("*" + p.name, False))
        elif p.kind is p.VAR_KEYWORD:
            out.append(("**" + p.name, False))
        else:
            out.append((p.name, p.default is not p.empty))
    return out


def test_classes_have_the_stub_members_and_signatures():
    checked = 0
    for name, node in stub_tree().items():
        obj = getattr(_viscera, name)
        if isinstance(node, ast.FunctionDef):
            assert runtime_params(obj) == params(node), name
            checked += 1
            continue
        if not isinstance(node, ast.ClassDef) or issubclass(obj, Exception):
            continue
        stub = class_members(node)
        runtime = {m for m in vars(obj) if not m.startswith("_") or m in DUNDERS}
        stub_names = {m for m in stub if not m.startswith("_") or m in DUNDERS}
        assert stub_names == runtime, (name, sorted(stub_names - runtime), sorted(runtime - stub_names))
        for m, item in stub.items():
            if not isinstance(item, ast.FunctionDef) or m in DUNDERS:
                continue
            if any(isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list):
                continue
            target = obj if m == "__init__" else getattr(obj, m)
            got = runtime_params(target)
            if got is not None:
                assert got == params(item), f"{name}.{m}: runtime {got}, stub {params(item)}"
                checked += 1
    assert checked > 40


def test_everything_public_has_a_docstring():
    for name in dir(_viscera):
        if not public(name) or name == "__version__":
            continue
        obj = getattr(_viscera, name)
        assert (obj.__doc__ or "").strip(), name
        if isinstance(obj, type) and not issubclass(obj, Exception):
            for m, v in vars(obj).items():
                if m.startswith("_"):
                    continue
                assert (getattr(v, "__doc__", None) or "").strip(), f"{name}.{m}"
