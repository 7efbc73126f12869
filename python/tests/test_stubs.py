"""The type stubs (basins/_basins.pyi) say what the native module takes: every
function and class it exports is stubbed, with the runtime's parameters."""

import ast
import inspect
from pathlib import Path

import basins
from basins import _basins

STUB = Path(basins.__file__).with_name("_basins.pyi")
FIELD_NAMES = [row["name"] for row in _basins.Protocol.fields()]


def stub_signatures():
    tree = ast.parse(STUB.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node.args
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and item.name == "__init__":
                    out[node.name] = item.args
            out.setdefault(node.name, None)
    return out


def parameter_names(args: ast.arguments, skip_self: bool):
    pos = [a.arg for a in args.posonlyargs + args.args]
    if skip_self:
        pos = pos[1:]
    return pos, [a.arg for a in args.kwonlyargs]


def test_every_export_has_a_stub_with_the_runtime_parameters():
    stubs = stub_signatures()
    exported = [n for n in dir(_basins) if not n.startswith("__") and n != "VERSION"]
    missing = [n for n in exported if n not in stubs]
    assert not missing, f"not in _basins.pyi: {missing}"
    checked = 0
    for name in exported:
        obj = getattr(_basins, name)
        if isinstance(obj, type) and issubclass(obj, BaseException):
            continue
        try:
            sig = inspect.signature(obj)
        except (ValueError, TypeError):
            continue  # a class without a constructor from Python
        args = stubs[name]
        assert args is not None, f"{name}: the stub has no __init__"
        pos, kw = parameter_names(args, skip_self=isinstance(obj, type))
        runtime_pos = [p.name for p in sig.parameters.values()
                       if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        runtime_kw = [p.name for p in sig.parameters.values() if p.kind == p.KEYWORD_ONLY]
        if any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values()):
            # `**fields`: the protocol's fields, which the stub spells out
            # (generated from the same table) after the named keywords.
            runtime_kw += FIELD_NAMES
        assert (pos, kw) == (runtime_pos, runtime_kw), name
        checked += 1
    assert checked >= 8


def test_the_public_functions_have_docstrings():
    for name in basins.__all__:
        obj = getattr(basins, name)
        assert (obj.__doc__ or "").strip(), f"basins.{name} has no docstring"
