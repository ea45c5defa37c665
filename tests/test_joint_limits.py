"""Arm joint limits under dynamics: far, under-table and any-orientation palm targets, physics on.

Each target is held for 5 control periods (``set_target; step; mj_step(nstep=20)``), one
target after the other without a reset (the arm arrives at each one moving). The measured arm
joints must stay within their range to ``TOLERANCE``.

The joints are read after every physics step. CI runs ``N_TARGETS`` targets per hand on one
seed; ``DEXTGEN_FULL_TESTS=1`` runs four seeds.

Worst overshoot (rad), 300 targets, seeds 0-3, every physics step:

============  ===========================  ===========================  =================
hand          before                       stiff end stops, arm         end stops 4 mrad
                                           links clear, braking         inside the range
============  ===========================  ===========================  =================
parallel jaw  0.0126 0.0092 0.0083 0.0091  0.0000 0.0018 0.0021 0.0027  0 0 0 0
Barrett       0.0014 0.0261 0.0643 0.0133  0.0000 0.0010 0.0005 0.0035  0 0 0 0
Shadow        0.0610 0.0529 0.0174 0.0179  0.0000 0.0012 0.0000 0.0015  0 0 0 0
============  ===========================  ===========================  =================

What the stiff stop alone let through was a joint driven into it, mostly by the table pressing on
a finger or bracket (Barrett seed 3: 7 contacts, the joint at 0.5 rad/s into its stop with its
servo target 10 mrad inside). Harder stops (solimp 0.99/0.999, or a direct stiffness of 1e6)
halved it, and blew up at the 2 ms step on parallel-jaw seed 2; a stop engaging
``scene.END_STOP_MARGIN`` inside the range keeps the give within the range.
"""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import os

import mujoco
import numpy as np
import pytest

from dextgen_ctrl.controller import PalmPoseController
from dextgen_ctrl.rotations import random_rotation
from dextgen_ctrl.scene import ARM_JOINTS, load_scene

HANDS = ("parallel_jaw", "barrett", "shadow")
FULL = os.environ.get("DEXTGEN_FULL_TESTS", "") not in ("", "0")
N_TARGETS = 300
SEEDS = (0, 1, 2, 3) if FULL else (1,)
#: The overshoot bound asserted (rad): the issue's 1e-3.
TOLERANCE = 1e-3


def palm_targets(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Mixed targets: far away (within 3 m), inside or under the table, anywhere over it; any
    orientation."""
    out = []
    for i in range(n):
        kind = i % 3
        if kind == 0:
            pos = rng.uniform(-3, 3, 3)
        elif kind == 1:
            pos = rng.uniform([0.2, -0.5, -0.5], [0.8, 0.5, 0.0])
        else:
            pos = rng.uniform([-0.2, -0.8, 0.0], [0.9, 0.8, 1.0])
        out.append((pos, random_rotation(rng)))
    return out


def worst_overshoot(hand: str, n: int, seed: int) -> np.ndarray:
    """Per arm joint: the largest excursion past its range (rad, 0 if none), after every physics step."""
    model = load_scene(hand)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    controller = PalmPoseController(model, data, hand)
    jids = [model.joint(j).id for j in ARM_JOINTS]
    adr = model.jnt_qposadr[jids]
    lo, hi = model.jnt_range[jids].T
    worst = np.zeros(7)
    for pos, rot in palm_targets(np.random.default_rng(seed), n):
        controller.set_target(pos, rot)
        for _ in range(5):
            controller.step()
            for _ in range(20):  # mj_step(model, data, nstep=20), read at every step
                mujoco.mj_step(model, data)
                q = data.qpos[adr]
                np.maximum(worst, np.maximum(lo - q, q - hi), out=worst)
            assert np.all(np.isfinite(data.qpos))
    return worst


@pytest.mark.parametrize("hand", HANDS)
def test_joint_limits_under_dynamics(hand: str) -> None:
    for seed in SEEDS:
        worst = worst_overshoot(hand, N_TARGETS, seed)
        assert worst.max() <= TOLERANCE, (hand, seed, np.round(worst, 4))
