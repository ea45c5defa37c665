"""The grip holds at the env's speeds (physics, the real arm controller).

Each try: the object at a seeded random table position and yaw; the scripted grasp of
:mod:`dextgen_ctrl.scripted` (palm above the object, for the cube turned to a face; descend;
close) up to the moment its lift would start; then the commanded palm position rises at
``speed`` m per control period up to ``LIFT`` m above the grasp, is carried sideways (a random
horizontal direction) at the same speed for ``CARRY_PERIODS`` periods and held for
``HOLD_PERIODS``. Held: the object is off the table (at least 0.15 m above its rest height),
still touches the hand, and its position in the palm frame is within ``tol`` of where it was when
the lift started.

The parallel-jaw gripper holds the 2 kg cube at the env's full speed (0.05 m per period:
``ControllerParams.max_translation``); see robots/README.md for the measurements and the causes
of the drops before (the arm's per-period servo kicks, soft pad contacts).
"""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import math
from functools import lru_cache

import mujoco
import numpy as np
import pytest

from dextgen_ctrl.controller import PalmPoseController
from dextgen_ctrl.hand_maps import HandCommandMap
from dextgen_ctrl.scene import HAND_PREFIX, load_scene, object_info
from dextgen_ctrl.scripted import OBJECT_RANGE, PHYSICS_STEPS, PickAndPlace, grasp_spec

FULL_SPEED = 0.05  #: the env's largest palm step per control period (m)
LIFT = 0.25  #: lift height above the grasp (m)
CARRY_PERIODS = 4
HOLD_PERIODS = 5


@lru_cache(maxsize=None)
def _model(hand: str, obj: str) -> mujoco.MjModel:
    return load_scene(hand, obj)


class _Rig:
    def __init__(self, hand: str, obj: str) -> None:
        self.hand, self.obj = hand, obj
        self.model = _model(hand, obj)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        mujoco.mj_forward(self.model, self.data)
        self.ctrl = PalmPoseController(self.model, self.data, hand)
        self.hand_map = HandCommandMap(self.model)
        self.spec = grasp_spec(hand, obj)
        self.rest = object_info(obj, hand).half_height
        m = self.model
        self.hand_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith(HAND_PREFIX)}
        self.object_body = m.body("object").id

    def touches_hand(self) -> bool:
        m, d = self.model, self.data
        for i in range(d.ncon):
            b1, b2 = m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]
            if (b1 == self.object_body and b2 in self.hand_bodies) or (b2 == self.object_body and b1 in self.hand_bodies):
                return True
        return False

    def palm_offset(self) -> np.ndarray:
        palm, rot = self.ctrl.palm_pose()
        return rot.T @ (self.data.body("object").xpos - palm)

    def trial(self, rng: np.random.Generator, speed: float) -> dict:
        """One grasp, lift, carry and hold; returns whether the object is held and how far it moved."""
        m, d = self.model, self.data
        (x0, x1), (y0, y1) = OBJECT_RANGE
        pos = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), self.rest])
        yaw = float(rng.uniform(-math.pi, math.pi))
        heading = float(rng.uniform(-math.pi, math.pi))  # carry direction
        mujoco.mj_resetDataKeyframe(m, d, 0)
        adr = m.joint("object_joint").qposadr[0]
        d.qpos[adr:adr + 3] = pos
        d.qpos[adr + 3:adr + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        mujoco.mj_forward(m, d)
        self.ctrl.reset()
        machine = PickAndPlace(self.ctrl, self.hand_map, self.spec, pos)
        for _ in range(150):  # the scripted grasp, up to its lift (the hand stays closed after it)
            if machine.phase == "lift":
                break
            machine.act()
            mujoco.mj_step(m, d, nstep=PHYSICS_STEPS)
        else:
            return {"held": False, "reason": "no grasp", "moved": math.inf}
        target, rot = self.ctrl.target_pose
        start = self.palm_offset()
        steps = [np.array([0.0, 0.0, min(speed, LIFT - k * speed)]) for k in range(math.ceil(LIFT / speed - 1e-9))]
        side = speed * np.array([math.cos(heading), math.sin(heading), 0.0])
        steps += [side] * CARRY_PERIODS + [np.zeros(3)] * HOLD_PERIODS
        for dp in steps:
            target = target + dp
            self.ctrl.set_target(target, rot)
            self.ctrl.step()
            mujoco.mj_step(m, d, nstep=PHYSICS_STEPS)
        moved = float(np.linalg.norm(self.palm_offset() - start))
        lifted = d.body("object").xpos[2] > self.rest + 0.15
        touching = self.touches_hand()
        return {"held": bool(lifted and touching), "lifted": bool(lifted), "touching": touching, "moved": moved}


def hold_rate(hand: str, obj: str, speed: float, tries: int, seed: int, tol: float) -> tuple[float, list[dict]]:
    rig = _Rig(hand, obj)
    rng = np.random.default_rng(seed)
    results = [rig.trial(rng, speed) for _ in range(tries)]
    ok = [r["held"] and r["moved"] < tol for r in results]
    return float(np.mean(ok)), results


def _summary(results: list[dict]) -> str:
    moved = np.array([r["moved"] for r in results])
    return (f"held {sum(r['held'] for r in results)}/{len(results)}, moved (mm) median "
            f"{np.median(moved) * 1e3:.1f} max {moved.max() * 1e3:.1f}")


def test_parallel_jaw_holds_cube_at_full_speed() -> None:
    """The 2 kg cube: >= 95 of 100 tries held within 1 cm of the grasp offset, lifted 0.25 m at
    0.05 m per period and carried sideways at 0.05 m per period (measured: 100/100, moved at most
    2.4 mm; before the fix 0/100: the cube dropped or slid ~0.3 m out of the grip)."""
    rate, results = hold_rate("parallel_jaw", "cube", FULL_SPEED, tries=100, seed=0, tol=0.01)
    assert rate >= 0.95, _summary(results)


def test_barrett_holds_sphere_at_full_speed() -> None:
    """The BarrettHand's sphere squeeze (0.5 kg; fingers commanded past contact press it up
    against the knuckles) holds at the env's full speed, 0.05 m per period (measured: 20/20 in
    the hand, moved at most 28 mm, 16/20 within 2 cm; at 0.02 m per period 20/20 within 2 cm).
    The old cage of position-held fingers held only at 0.005 m per period (0/20 at 0.02)."""
    rate, results = hold_rate("barrett", "sphere", FULL_SPEED, tries=20, seed=0, tol=0.03)
    assert rate >= 0.9, _summary(results)


def test_shadow_holds_sphere_pinch_at_0p02() -> None:
    """The ShadowHand pinch (0.2 kg sphere) holds at 0.02 m per period (measured: 19/20, median
    8 mm; 18/20 at 0.03, 12/20 at the env's 0.05)."""
    rate, results = hold_rate("shadow", "sphere", 0.02, tries=20, seed=0, tol=0.02)
    assert rate >= 0.8, _summary(results)
