"""Offscreen rendering helpers: one renderer factory with a clear error, image and video writers.

Rendering uses ``MUJOCO_GL=egl`` by default on machines without a display (set by
``import dextgen_ctrl``). On Debian/Ubuntu the system packages are ``libegl1 libegl-mesa0
libgl1-mesa-dri`` (EGL), or ``libosmesa6`` with ``MUJOCO_GL=osmesa``; ``make setup`` installs
the EGL ones when it can.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import mujoco
import numpy as np

from dextgen_common.files import atomic_path

__all__ = ["RenderingUnavailable", "make_renderer", "write_image", "write_video"]


class RenderingUnavailable(RuntimeError):
    """Offscreen OpenGL could not be initialised; the message names the missing package."""


def make_renderer(model: mujoco.MjModel, height: int = 480, width: int = 640) -> mujoco.Renderer:
    """A :class:`mujoco.Renderer`, or :class:`RenderingUnavailable` saying what to install."""
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as e:  # mujoco raises FatalError / RuntimeError / ImportError variants
        backend = os.environ.get("MUJOCO_GL", "glfw")
        hint = {
            "egl": "install the EGL libraries: `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri`",
            "osmesa": "install OSMesa: `apt-get install libosmesa6`",
        }.get(backend, "set MUJOCO_GL=egl (or osmesa) for offscreen rendering")
        raise RenderingUnavailable(f"offscreen rendering failed with MUJOCO_GL={backend}: {e}; {hint}") from e


def write_image(path: Path, image: np.ndarray) -> Path:
    """Write an RGB image (PNG, atomically)."""
    import imageio.v3 as iio

    with atomic_path(path) as tmp:
        iio.imwrite(tmp, image)
    return Path(path)


def write_video(path: Path, frames: Iterable[np.ndarray], fps: float = 25.0) -> Path:
    """Write RGB frames as an H.264 mp4 (atomically)."""
    import imageio.v2 as imageio

    with atomic_path(path) as tmp:
        with imageio.get_writer(tmp, fps=fps, codec="libx264", macro_block_size=8,
                                ffmpeg_log_level="error", format="FFMPEG") as w:
            for f in frames:
                w.append_data(np.asarray(f))
    return Path(path)
