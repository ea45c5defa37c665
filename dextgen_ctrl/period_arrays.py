"""The arrays of the compiled control period, and their one owner.

:func:`.ik_kernel.control_period` reads and writes three packed arrays (layouts in
:mod:`.kernel_layout`): ``P``, the period's poses and scalars (the commanded and the tracked
palm pose, the frame task's cost); ``S``, its constants (rate limits, gains, damping, the table
top); ``V``, one column per arm joint (ranges, servo constants, the configuration ``q`` and its
start ``q0``, the QP's vectors). :class:`PeriodArrays` allocates them and packs the constants
from explicit inputs: the controller's :class:`.controller_params.ControllerParams` and the mink
tasks and limits built from them, once, when the controller is made (the params are frozen: new
tuning is a new controller), so nothing is compared per period.
"""

from __future__ import annotations

import math

import numpy as np

from . import ik_kernel as _k

__all__ = ["PeriodArrays"]


class PeriodArrays:
    """``P``, ``S`` and ``V`` of one controller (zeros until :meth:`load_joints` and
    :meth:`load_params`), and ``vmax dt`` of the velocity limit in ``V`` for the last ``dt``
    asked for (:meth:`step_max_for`)."""

    def __init__(self) -> None:
        self.P = np.zeros(_k.PL.SIZE)
        self.S = np.zeros(_k.SL.SIZE)
        self.V = np.zeros((_k.VL.SIZE, 7))
        self._vmax = np.zeros(7)
        #: the ``dt`` of the ``vmax dt`` in ``V`` (``None``: none yet)
        self.step_dt: float | None = None

    def load_joints(self, jnt_range: np.ndarray, limit_margin: float, ff_per_period: np.ndarray,
                    ctrl_range: np.ndarray) -> None:
        """The joints' columns of ``V``: the ranges (``jnt_range`` (7, 2) rad, and inside it by
        ``limit_margin``), the servos' velocity feed-forward per period and ctrl range (7, 2)."""
        V = self.V
        V[_k.VL.RANGE_LO], V[_k.VL.RANGE_HI] = jnt_range[:, 0], jnt_range[:, 1]
        V[_k.VL.LO], V[_k.VL.HI] = jnt_range[:, 0] + limit_margin, jnt_range[:, 1] - limit_margin
        V[_k.VL.FF] = ff_per_period
        V[_k.VL.CTRL_LO], V[_k.VL.CTRL_HI] = ctrl_range[:, 0], ctrl_range[:, 1]

    def load_params(self, params, frame_task, posture_task, config_limit, velocity_limit,
                    table_top: float | None, finger_sync_height: float) -> None:
        """The period's constants from ``params`` (a ``ControllerParams``) and the mink objects
        made from them: the frame and posture tasks' costs, gains and damping, the posture
        target, the configuration limit's bounds and gain, the velocity limit (rad/s), the
        table top (``None``: no table limit) and the height below which the fingers are synced."""
        p, V = params, self.V
        self.P[_k.PL.FRAME_COST] = frame_task.cost
        V[_k.VL.POSTURE_COST], V[_k.VL.POSTURE_TARGET] = posture_task.cost, posture_task.target_q
        V[_k.VL.LOWER], V[_k.VL.UPPER] = config_limit.lower, config_limit.upper
        self._vmax[:] = velocity_limit.limit
        self.step_dt = None
        _k.SL.fill(self.S, complete=True, MAX_TRANSLATION=p.max_translation, MAX_ROTATION=p.max_rotation,
                   LEASH_POS=p.target_leash[0], LEASH_ROT=p.target_leash[1], FRAME_GAIN=frame_task.gain,
                   FRAME_LM=frame_task.lm_damping, POSTURE_GAIN=posture_task.gain,
                   POSTURE_LM=posture_task.lm_damping, DAMPING=p.damping, LIMIT_GAIN=config_limit.gain,
                   TABLE_TOP=-math.inf if table_top is None else table_top,
                   FEEDFORWARD=float(p.velocity_feedforward), MAX_LEAD=p.max_lead, FINGER_SYNC=finger_sync_height,
                   DETECT=p.collision_detection_distance)

    @property
    def step_max(self) -> np.ndarray:
        """``vmax dt`` per joint (a view into ``V``)."""
        return self.V[_k.VL.STEP_MAX]

    def step_max_for(self, dt: float) -> np.ndarray:
        """``vmax dt`` for this ``dt`` in ``V`` (recomputed only when ``dt`` changes)."""
        if dt != self.step_dt:
            self.step_dt = dt
            self.V[_k.VL.STEP_MAX] = self._vmax * dt
        return self.V[_k.VL.STEP_MAX]
