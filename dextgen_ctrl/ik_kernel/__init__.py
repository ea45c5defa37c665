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
dropped whenever one of its files changes (:func:`dextgen_ctrl.numba_cache.drop_stale`).
"""

from __future__ import annotations

from pathlib import Path

from ..numba_cache import drop_stale

_HERE = Path(__file__).parent
drop_stale(_HERE / "__pycache__", [f.stem for f in _HERE.glob("*.py")],
           list(_HERE.glob("*.py")) + [_HERE.parent / "kernel_layout.py"])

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
