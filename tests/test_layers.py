"""The packages' edges: the libraries import neither the command line (dextgen) nor the benchmarks."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]

#: package -> the top-level packages of this project it must not import (not even lazily)
FORBIDDEN = {
    # the leaf every layer may use: atomic writes, the process-alive check, JSON flags, the stop signals
    "dextgen_common": {"dextgen", "benchmarks", "policies", "dextgen_ctrl", "retargeting", "dextgen_robots"},
    "dextgen_ctrl": {"dextgen", "benchmarks", "policies"},
    "retargeting": {"dextgen", "benchmarks", "policies"},
    "policies": {"dextgen", "benchmarks", "dextgen_ctrl", "retargeting"},
}


def _imported_tops(path: Path) -> set[str]:
    tops = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            tops.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            tops.add((node.module or "").split(".")[0])
    return tops


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_library_package_imports_no_layer_above(package):
    bad = {str(f.relative_to(ROOT)): sorted(_imported_tops(f) & FORBIDDEN[package])
           for f in sorted((ROOT / package).rglob("*.py"))}
    assert {f: b for f, b in bad.items() if b} == {}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _module_imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (top level or inside functions), resolved: a name
    imported from a package that is itself a module counts as that module."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def test_no_import_circle():
    """No module of the libraries reaches itself through imports (lazy ones too): an env does
    not import a policy that imports the env, the run does not import its command line."""
    files = [f for pkg in ("dextgen_common", "dextgen_ctrl", "retargeting", "policies", "benchmarks", "dextgen")
             for f in sorted((ROOT / pkg).rglob("*.py"))]
    modules = {_module_name(f) for f in files}
    graph = {_module_name(f): _module_imports(f, modules) for f in files}
    # parents' __init__ run before a submodule, but a package importing its own modules is not a circle
    state: dict[str, int] = {}
    circles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph.get(m, ())):
            if n.startswith(m + ".") or m.startswith(n + "."):
                continue  # a package and its own submodules
            if state.get(n) == 1:
                circles.append(stack[stack.index(n):] + [n] if n in stack else [m, n])
            elif n not in state:
                visit(n, stack + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert circles == [], " ; ".join(" -> ".join(c) for c in circles)
