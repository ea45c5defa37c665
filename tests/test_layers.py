"""The packages' edges: the libraries import neither the command line (dextgen) nor the benchmarks."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]

#: package -> the top-level packages of this project it must not import (not even lazily)
FORBIDDEN = {
    # the leaf every layer may use: atomic writes, the process-alive check, JSON flags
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
