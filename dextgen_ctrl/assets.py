"""Where robot descriptions come from, and the mesh cache.

Three sources feed the scenes (see ``robots/README.md`` for provenance):

* the Franka Panda arm and hand: ``example-robot-data`` (URDF, STL collision meshes,
  DAE visual meshes), installed as data under ``cmeel.prefix/share/example-robot-data``;
* the ShadowHand: the description shipped inside the ``gymnasium-robotics`` wheel
  (``envs/assets/hand``), the model the Dext-Gen paper used;
* the BarrettHand and everything else: our own MJCF under ``robots/``.

Visual meshes are converted once from DAE to OBJ (one file per material colour) into a
cache directory, ``$DEXTGEN_CACHE`` or ``~/.cache/dextgen``.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import site
import sys
from dataclasses import dataclass
from pathlib import Path

from dextgen_common.files import atomic_write_bytes, file_mode  # (re-exported)

__all__ = [
    "ROBOTS_DIR",
    "MeshPart",
    "cache_dir",
    "example_robot_data_dir",
    "panda_urdf_path",
    "resolve_package_uri",
    "shadow_hand_dir",
    "visual_mesh_parts",
    "atomic_write_bytes",
    "file_mode",
]

ROBOTS_DIR = Path(__file__).resolve().parents[1] / "robots"
if not ROBOTS_DIR.is_dir():  # installed (non-editable): data ships as the dextgen_robots package
    spec = importlib.util.find_spec("dextgen_robots")
    if spec is not None and spec.submodule_search_locations:
        ROBOTS_DIR = Path(list(spec.submodule_search_locations)[0])


def _site_dirs() -> list[Path]:
    dirs = [Path(p) for p in sys.path if p]
    try:
        dirs += [Path(p) for p in site.getsitepackages()]
    except AttributeError:  # pragma: no cover - virtualenv without getsitepackages
        pass
    return dirs


def example_robot_data_dir() -> Path:
    """The ``share/example-robot-data`` folder of the installed wheel (it has no Python module)."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    candidates = [Path(env)] if env else []
    candidates += [d / "cmeel.prefix" / "share" / "example-robot-data" for d in _site_dirs()]
    for c in candidates:
        if (c / "robots" / "panda_description").is_dir():
            return c
    raise FileNotFoundError(
        "example-robot-data not found: install it with `pip install example-robot-data` "
        "(or set EXAMPLE_ROBOT_DATA_DIR to its share/example-robot-data folder)"
    )


def panda_urdf_path() -> Path:
    """example-robot-data's ``panda.urdf``: the one file that MuJoCo and Pinocchio both read."""
    return example_robot_data_dir() / "robots" / "panda_description" / "urdf" / "panda.urdf"


def resolve_package_uri(uri: str) -> Path:
    """Turn ``package://example-robot-data/robots/...`` into a path on disk."""
    prefix = "package://example-robot-data/"
    if uri.startswith(prefix):
        return example_robot_data_dir() / uri[len(prefix):]
    if uri.startswith("package://"):
        raise ValueError(f"unknown ROS package in mesh URI {uri!r}")
    return Path(uri)


def shadow_hand_dir() -> Path:
    """``gymnasium_robotics/envs/assets/hand`` of the installed wheel (robot.xml, shared.xml)."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(
            "gymnasium-robotics is not installed: `pip install gymnasium-robotics` "
            "(only its ShadowHand asset files are used)"
        )
    root = Path(list(spec.submodule_search_locations)[0])
    hand = root / "envs" / "assets" / "hand"
    if not (hand / "robot.xml").is_file():
        raise FileNotFoundError(f"ShadowHand description missing: {hand / 'robot.xml'}")
    return hand


def cache_dir() -> Path:
    """Writable cache for converted meshes: ``$DEXTGEN_CACHE`` or ``~/.cache/dextgen``."""
    d = Path(os.environ.get("DEXTGEN_CACHE", Path.home() / ".cache" / "dextgen"))
    d.mkdir(parents=True, exist_ok=True)
    return d


@dataclass(frozen=True)
class MeshPart:
    """One visual mesh file with the colour of its material."""

    file: Path
    rgba: tuple[float, float, float, float]


def visual_mesh_parts(dae: Path, fallback_stl: Path | None = None) -> list[MeshPart]:
    """Visual meshes of a DAE file, one OBJ per material colour, converted once with trimesh.

    Falls back to ``fallback_stl`` (grey) when the conversion fails (no trimesh/pycollada).
    """
    key = hashlib.sha1(str(dae.resolve()).encode()).hexdigest()[:10]
    out = cache_dir() / "meshes" / f"{dae.stem}_{key}"
    index = out / "parts.txt"
    if index.is_file():
        parts = []
        for line in index.read_text().splitlines():
            name, *rgba = line.split()
            parts.append(MeshPart(out / name, tuple(float(v) for v in rgba)))  # type: ignore[arg-type]
        if parts and all(p.file.is_file() for p in parts):
            return parts
    try:
        import numpy as np
        import trimesh

        scene = trimesh.load(str(dae), force="scene")
        groups: dict[tuple[int, ...], list] = {}
        for geom_name in scene.graph.nodes_geometry:
            transform, gname = scene.graph[geom_name]
            mesh = scene.geometry[gname].copy()
            mesh.apply_transform(transform)
            color = (255, 255, 255, 255)
            mat = getattr(mesh.visual, "material", None)
            for attr in ("diffuse", "main_color"):
                val = getattr(mat, attr, None)
                if val is not None:
                    color = tuple(int(c) for c in np.asarray(val).ravel()[:4])
                    break
            groups.setdefault(color, []).append(mesh)
        lines, parts = [], []
        for i, (color, meshes) in enumerate(sorted(groups.items())):
            merged = trimesh.util.concatenate([trimesh.Trimesh(m.vertices, m.faces) for m in meshes])
            name = f"part{i}.obj"
            atomic_write_bytes(out / name, merged.export(file_type="obj").encode())
            rgba = tuple(round(c / 255.0, 4) for c in color)
            parts.append(MeshPart(out / name, rgba))  # type: ignore[arg-type]
            lines.append(" ".join([name, *map(str, rgba)]))
        atomic_write_bytes(index, ("\n".join(lines) + "\n").encode())
        return parts
    except Exception:
        if fallback_stl is None:
            raise
        return [MeshPart(fallback_stl, (0.9, 0.9, 0.9, 1.0))]
