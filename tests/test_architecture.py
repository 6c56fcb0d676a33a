"""The layout's rules, checked on the source: imports flow one way through the layers, no private
name crosses a package, and imports sit at module level unless a measured reason is listed.

Layers, bottom to top (docs/architecture.md):
``errors -> model -> batching -> kinematics -> dynamics -> hydraulics, soil -> machines -> export
-> design -> cycles -> identify -> control -> sim -> study, env -> report -> cli``. A module may import from its
own package and from lower layers only; packages that share a layer (``hydraulics`` and ``soil``,
``study`` and ``env``) do not import each other.
"""

from __future__ import annotations

import ast
from importlib import resources
from pathlib import Path

import pytest

SRC = Path(str(resources.files("backhoe")))

LAYERS = {
    "errors": 0,
    "model": 1,
    "batching": 1.5,
    "kinematics": 2,
    "dynamics": 3,
    "hydraulics": 4,
    "soil": 4,
    "machines": 5,
    "export": 5.2,
    "design": 5.5,
    "cycles": 6,
    "identify": 6.5,
    "control": 7,
    "sim": 8,
    "study": 8.5,
    "env": 8.5,
    "report": 9,
    "cli": 10,
}

# Function-level imports kept on purpose: what they defer and why (measured in a fresh process).
DEFERRED = {
    "numba": "optional dependency (extra 'fast'); absent means the numpy path",
    "matplotlib": "0.4 s to import; only figure writers need it",
    "matplotlib.pyplot": "as matplotlib",
    "matplotlib.animation": "as matplotlib",
    "scipy.integrate": "0.7 s to import (scipy.special); only solve_ivp and the cycle energy integral need it",
    "backhoe.dynamics.symbolic": "imports SymPy (0.4-0.7 s); needed only when a disk cache misses or for LaTeX",
    "sympy": "as backhoe.dynamics.symbolic",
    "backhoe.dynamics.symbolic_regressor": "imports SymPy; needed only when the regressor's disk cache misses",
    "backhoe.dynamics.compiled": "imports numba (0.8 s); only the compiled dynamics need it",
    "backhoe.kinematics.compiled": "imports numba (0.8 s); only the compiled tip kinematics need it",
    "backhoe.hydraulics.compiled": "imports numba (0.8 s); only the compiled cylinder kinematics need it",
    "backhoe.sim.compiled": "imports numba (0.8 s); only a run on the compiled kernel needs it",
    "backhoe.sim.kernel.codegen": "imports numba (0.8 s); only a run on the compiled kernel needs it",
    "scipy.interpolate": "0.6 s to import; only the continuous-controller reference needs it",
    "scipy.optimize": "0.4-0.6 s to import; only the ratings' pose search needs it",
    "scipy.signal": "1-2 s to import (2.3 s measured after backhoe); only the identification's filters need it",
    "pyarrow": "optional dependency (extra 'parquet'); only a sweep written to .parquet needs it",
    "pyarrow.parquet": "as pyarrow",
    "cvxpy": "optional dependency (extra 'identify'); 1-2 s to import; only the physically consistent fit needs it",
    "distributed": "optional dependency (extra 'study'); 0.6 s to import; only a study run on Dask needs it",
}


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = [p for p in rel.parts if p != "__init__"]
        yield path, parts


def _package(parts):
    return parts[0] if parts else ""


def _imports(tree):
    """(node, imported module, names, inside a function) for every import of the module."""
    out = []

    def visit(node, in_func):
        for child in ast.iter_child_nodes(node):
            inner = in_func or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(child, ast.ImportFrom) and child.module:
                out.append((child, child.module, [a.name for a in child.names], in_func))
            elif isinstance(child, ast.Import):
                for a in child.names:
                    out.append((child, a.name, [], in_func))
            visit(child, inner)

    visit(tree, False)
    return out


def _all_imports():
    for path, parts in _modules():
        tree = ast.parse(path.read_text())
        for node, module, names, in_func in _imports(tree):
            yield path, parts, node, module, names, in_func


def test_imports_flow_down_the_layers():
    bad = []
    for path, parts, node, module, _, _ in _all_imports():
        if not module.startswith("backhoe.") or not parts:
            continue
        here, there = _package(parts), module.split(".")[1]
        if here == there or here not in LAYERS:
            continue
        if there not in LAYERS:
            bad.append(f"{path.relative_to(SRC)}:{node.lineno} imports unknown layer {module}")
        elif LAYERS[there] >= LAYERS[here]:
            bad.append(
                f"{path.relative_to(SRC)}:{node.lineno}: {here} imports {module} (not lower)"
            )
    assert not bad, "\n".join(bad)


def test_no_private_name_crosses_a_package():
    bad = []
    for path, parts, node, module, names, _ in _all_imports():
        if not module.startswith("backhoe.") or not parts:
            continue
        if _package(parts) == module.split(".")[1]:
            continue
        for name in names:
            if name.startswith("_") and not name.startswith("__"):
                bad.append(f"{path.relative_to(SRC)}:{node.lineno} imports {module}.{name}")
    # attribute access on an imported backhoe module: `dyn._load_torque`
    for path, parts in _modules():
        tree = ast.parse(path.read_text())
        aliases = {}
        for node, module, _names, _ in _imports(tree):
            if isinstance(node, ast.ImportFrom) and module.startswith("backhoe"):
                for a in node.names:
                    full = f"{module}.{a.name}"
                    if full.split(".")[1] != _package(parts):
                        aliases[a.asname or a.name] = full
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
            ):
                bad.append(
                    f"{path.relative_to(SRC)}:{node.lineno} uses {aliases[node.value.id]}.{node.attr}"
                )
    assert not bad, "\n".join(bad)


def test_imports_are_at_module_level():
    bad = [
        f"{path.relative_to(SRC)}:{node.lineno} imports {module} inside a function"
        for path, _, node, module, names, in_func in _all_imports()
        if in_func
        and module not in DEFERRED
        and module.split(".")[0] not in DEFERRED
        and not all(f"{module}.{name}" in DEFERRED for name in names or ["?"])
    ]
    assert not bad, f"{len(bad)} function-level imports:\n" + "\n".join(bad)


@pytest.mark.parametrize("package", sorted(k for k in LAYERS if (SRC / k).is_dir()))
def test_each_package_has_a_face(package):
    """A subpackage's __init__ says what it holds (its docstring)."""
    init = SRC / package / "__init__.py"
    assert ast.get_docstring(ast.parse(init.read_text())), f"{package}/__init__.py has no docstring"
