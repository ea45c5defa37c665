"""Compiled (numba) inner loop of :class:`~dextgen_ctrl.controller.PalmPoseController`.

A control period is a handful of small dense operations on 3-vectors, quaternions and 7x7
matrices: as numpy and MuJoCo calls the interpreter's overhead dominates it, compiled it is one
call. The arithmetic is the Python path's, tested equal to it and to :func:`mink.solve_ik`.
One concept per module, as in mink:

* :mod:`.lie` — quaternions, rotation matrices, the SE(3) log and its Jacobian;
* :mod:`.tasks` — the palm's frame task, the posture task, the QP objective (``H``, ``c``) they make;
* :mod:`.limits` — the configuration and velocity limits (a box on ``dq``) and the table limit's rows;
* :mod:`.qp` — the QP from the tasks and the box (:func:`qp_problem`) and its solvers (:func:`box_qp`);
* :mod:`.servo` — ``q += dq``, the servo command, braking margins (:func:`brake`);
* :mod:`.period` — the packed state, a whole period (:func:`sync_prepare`, :func:`control_period`)
  and :func:`warm_up`.

Quaternions are ``wxyz`` like MuJoCo's and mink's. The first call compiles the functions; the
machine code is cached under ``__pycache__`` (numba ``cache=True``). Numba checks a cached
function against its own file only, while a function here holds the compiled code of the
functions it calls in the sibling modules (and the layouts it read): so the package's cache is
dropped whenever one of its files changes (:func:`_drop_stale_cache`).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _drop_stale_cache() -> None:
    """Delete this package's numba cache files (``__pycache__/<module>.*.nbi``, ``.nbc``) when
    the package's sources (and the layout helper's) differ from those the stamp
    ``__pycache__/sources.sha256`` records, then record them. Only the in-tree cache is
    checked; where it cannot be read or written, nothing is done."""
    here = Path(__file__).parent
    sources = sorted(here.glob("*.py")) + [here.parent / "kernel_layout.py"]
    cache = here / "__pycache__"
    stamp = cache / "sources.sha256"
    try:
        digest = hashlib.sha256()
        for f in sources:
            digest.update(f.name.encode() + b"\0" + f.read_bytes())
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return
        modules = {f.stem for f in sources if f.parent == here}
        cache.mkdir(exist_ok=True)
        for f in cache.iterdir():
            if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in modules:
                f.unlink(missing_ok=True)
        tmp = cache / f"sources.sha256.{os.getpid()}.tmp"
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)
    except OSError:
        pass


_drop_stale_cache()

from .lie import mat2quat, se3_log_jlog  # noqa: E402
from .limits import TL, geoms_near, lowest, lowest_point, normal_row, table_rows  # noqa: E402
from .period import (PERIOD_BOX, PERIOD_DONE, PERIOD_TABLE, PERIOD_TABLE_INTERIOR, PL, SL, VL,  # noqa: E402
                     advance_target, control_period, pose_hinge_bodies, prepare_q, relative_poses, sync_hand,
                     sync_prepare, warm_up)
from .qp import IWSL, WSL, box_qp, qp_problem  # noqa: E402
from .servo import BL, BRAKE_SAFETY, brake, integrate, servo_command  # noqa: E402

__all__ = ["BL", "BRAKE_SAFETY", "IWSL", "PL", "SL", "TL", "VL", "WSL", "PERIOD_BOX", "PERIOD_DONE", "PERIOD_TABLE",
           "PERIOD_TABLE_INTERIOR", "advance_target", "box_qp", "brake", "control_period", "geoms_near", "integrate",
           "lowest", "lowest_point", "mat2quat", "normal_row", "pose_hinge_bodies", "prepare_q", "qp_problem",
           "relative_poses", "se3_log_jlog", "servo_command", "sync_hand", "sync_prepare", "table_rows", "warm_up"]
