"""The public API of ``dextgen_ctrl``: every name of ``__all__`` resolves, lazily, to the object
its defining module holds; ``import dextgen_ctrl`` stays cheap."""

import ast
import importlib
import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

import dextgen_ctrl

INIT = Path(dextgen_ctrl.__file__)


def test_all_is_the_table_sorted_and_unique():
    names = [n for names in dextgen_ctrl._API.values() for n in names]
    assert len(names) == len(set(names))
    assert dextgen_ctrl.__all__ == sorted(names)


@pytest.mark.parametrize("name", dextgen_ctrl.__all__)
def test_name_resolves_to_its_defining_module(name):
    module = importlib.import_module(f"dextgen_ctrl.{dextgen_ctrl._MODULE_OF[name]}")
    obj = getattr(dextgen_ctrl, name)
    assert obj is getattr(module, name)
    if inspect.isclass(obj) or inspect.isfunction(obj):  # defined there, not re-exported from elsewhere
        assert obj.__module__ == module.__name__
    assert name in module.__dict__


def test_dir_lists_the_public_names():
    listed = dir(dextgen_ctrl)
    assert set(dextgen_ctrl.__all__) <= set(listed)
    assert "__version__" in listed and listed == sorted(listed)


def test_unknown_names_and_submodules():
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        dextgen_ctrl.no_such_name  # noqa: B018
    assert not hasattr(dextgen_ctrl, "_place_object")
    from dextgen_ctrl import scene  # a submodule still imports as one

    assert scene.load_scene is dextgen_ctrl.load_scene


def test_type_checking_imports_match_the_table():
    """The ``if TYPE_CHECKING:`` imports (for type checkers and editors) name the same modules and names."""
    tree = ast.parse(INIT.read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If) and getattr(n.test, "id", None) == "TYPE_CHECKING")
    imported: dict[str, set[str]] = {}
    for node in block.body:
        assert isinstance(node, ast.ImportFrom) and node.level == 1
        imported.setdefault(node.module, set()).update(a.name for a in node.names)
    assert imported == {m: set(names) for m, names in dextgen_ctrl._API.items()}


def test_import_is_cheap():
    """``import dextgen_ctrl`` registers the envs and loads none of MuJoCo, the controller or torch;
    a public name brings its module in."""
    code = ("import sys, json, dextgen_ctrl; before = sorted(sys.modules); dextgen_ctrl.rot6d_from_matrix; "
            "print(json.dumps([before, sorted(sys.modules)]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before, after = json.loads(out.stdout)
    assert not {"mujoco", "mink", "pinocchio", "torch", "numba"} & set(before)
    assert {m for m in before if m.startswith("dextgen_ctrl")} == {
        "dextgen_ctrl", "dextgen_ctrl.envs", "dextgen_ctrl.envs.layout", "dextgen_ctrl.grasped_start"}
    assert "dextgen_ctrl.rotations" in after and "mujoco" not in after
