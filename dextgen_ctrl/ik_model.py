"""The mink controller's IK model and the tables its compiled period reads from the scene.

:func:`build_ik_model` is a kinematic copy of the scene: the arm's 7 hinges are its only
degrees of freedom and the hand is a set of rigid bodies, posed from the simulation before each
solve (:func:`_hand_sync_tables`: the palm chain at its commanded angles, the fingers as
measured while near the table). :func:`_servo_gains` and :func:`_brake_table` read the arm
servos' constants for the velocity feed-forward and the braking of torque-limited servos.
"""

from __future__ import annotations

import copy
from functools import lru_cache
from typing import NamedTuple

import mujoco
import numpy as np

from . import ik_kernel as _k
from .scene import ARM_JOINTS, CONTROL_PERIOD, HAND_PREFIX, build_scene_spec

__all__ = ["FINGER_SYNC_HEIGHT", "build_ik_model"]

#: The IK model's finger bodies are re-posed from the simulation while a hand geom's bounding
#: sphere is less than this (m) above the table (they matter only for the table clearance).
FINGER_SYNC_HEIGHT = 0.1


def build_ik_model(hand: str) -> mujoco.MjModel:
    """A fresh copy of :func:`_ik_model_template` (the controller edits its body poses)."""
    return copy.deepcopy(_ik_model_template(hand))


@lru_cache(maxsize=8)
def _ik_model_template(hand: str) -> mujoco.MjModel:
    """Kinematic copy of the scene for the IK: the arm's 7 joints are its only degrees of
    freedom; the hand is a set of rigid bodies (their poses are set from the simulation by
    :class:`.controller.PalmPoseController`); the world has the table and no object."""
    spec = build_scene_spec(hand)
    spec.compile()  # resolves the attached hand subtree, so its elements can be deleted
    for group in (spec.actuators, spec.tendons, spec.equalities, spec.sensors, spec.pairs, spec.excludes):
        for element in list(group):
            spec.delete(element)
    for joint in list(spec.joints):
        if joint.name not in ARM_JOINTS:
            spec.delete(joint)
    model = spec.compile()
    assert model.nv == len(ARM_JOINTS)
    return model


def _hand_bodies(model: mujoco.MjModel) -> list[str]:
    return [model.body(b).name for b in range(model.nbody) if model.body(b).name.startswith(HAND_PREFIX)]



class _HandSync(NamedTuple):
    """What :func:`.ik_kernel.sync_hand` reads to pose the IK model's moving hand bodies."""

    chain: list[tuple[int, int, int]]  #: (sim body, sim parent, IK body) between flange and palm site
    chain_f: np.ndarray  #: per chain body: hinge axis, anchor, body pos and quat at angle 0
    chain_i: np.ndarray  #: per chain body: its actuator, its IK body
    fing_i: np.ndarray  #: per finger body: sim body, sim parent, IK body


def _hand_sync_tables(model: mujoco.MjModel, ik: mujoco.MjModel) -> _HandSync:
    """The hand bodies that move relative to their parent in the simulation (they carry
    joints); their relative poses are set in the IK model before each solve. Those between the
    flange and the palm site (the ShadowHand's wrist) at their actuators' targets; the fingers
    as measured while the hand is within :data:`FINGER_SYNC_HEIGHT` of the table (their poses
    only matter for the table clearance)."""
    palm_chain: set[int] = set()
    b = int(model.site_bodyid[model.site("palm").id])
    while b > 0:
        palm_chain.add(b)
        b = int(model.body_parentid[b])
    chain: list[tuple[int, int, int]] = []
    fingers: list[tuple[int, int]] = []
    for n in _hand_bodies(ik):
        sid = model.body(n).id
        if model.body_jntnum[sid] == 0:
            continue
        if sid in palm_chain:
            chain.append((sid, int(model.body_parentid[sid]), ik.body(n).id))
        else:
            fingers.append((sid, ik.body(n).id))
    fing_sim = np.array([f[0] for f in fingers], dtype=np.int64)
    fing_i = np.stack([fing_sim, model.body_parentid[fing_sim], [f[1] for f in fingers]],
                      axis=1).astype(np.int64).reshape(-1, 3)
    chain_f, chain_i = _palm_chain_hinges(model, chain)
    return _HandSync(chain, chain_f, chain_i, fing_i)


def _palm_chain_hinges(model: mujoco.MjModel, chain: list[tuple[int, int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """Packed palm-chain bodies for :func:`.ik_kernel.sync_hand`: per body its hinge axis,
    anchor and pose at angle 0, and its actuator and IK body. Each has one hinge driven by a
    position actuator and is posed at the actuator's target (ctrl), not at the measured angle:
    following a weak wrist servo's measured angle closes a loop (arm moves -> wrist swings ->
    IK chases it) that oscillates."""
    act_of_joint = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)
                    if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
    chain_act, axes, anchors = [], [], []
    for sid, _, _ in chain:
        j = int(model.body_jntadr[sid])
        if (model.body_jntnum[sid] != 1 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE
                or j not in act_of_joint):
            raise NotImplementedError(f"palm-chain body {model.body(sid).name!r} needs one actuated hinge")
        axes.append(model.jnt_axis[j])
        anchors.append(model.jnt_pos[j])
        chain_act.append(act_of_joint[j])
    sim_ids = [c[0] for c in chain]
    chain_f = np.hstack([np.array(axes, dtype=float).reshape(-1, 3), np.array(anchors, dtype=float).reshape(-1, 3),
                         model.body_pos[sim_ids].reshape(-1, 3), model.body_quat[sim_ids].reshape(-1, 4)])
    chain_i = np.array([(a, c[2]) for a, c in zip(chain_act, chain)], dtype=np.int64).reshape(-1, 2)
    return chain_f, chain_i


def _servo_gains(model: mujoco.MjModel, act: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kv) of the arm's position servos: ``force = kp (ctrl - q) - kv qdot``."""
    return model.actuator_gainprm[act, 0], -model.actuator_biasprm[act, 2]


def _brake_table(model: mujoco.MjModel, jnt: np.ndarray, act: np.ndarray,
                 margin: float) -> tuple[np.ndarray, bool]:
    """The constants of :func:`.ik_kernel.brake` per arm joint (servo gains, torque limit,
    physics step and steps per period, the range ``margin`` inside the joint limits, an
    inertia floor), and whether any servo is torque-limited (only those are braked)."""
    kp, kv = _servo_gains(model, act)
    dof = model.jnt_dofadr[jnt]
    limited = (model.actuator_forcelimited[act] == 1) | (
        (model.actuator_forcelimited[act] == 2) & (model.actuator_forcerange[act, 1] > 0))
    tau = np.where(limited, np.minimum(-model.actuator_forcerange[act, 0], model.actuator_forcerange[act, 1]), np.inf)
    B = np.zeros((7, _k.BL.SIZE))
    B[:, _k.BL.KP], B[:, _k.BL.KV], B[:, _k.BL.TAU] = kp, kv, tau
    B[:, _k.BL.DT], B[:, _k.BL.NSUB] = model.opt.timestep, round(CONTROL_PERIOD / model.opt.timestep)
    rng = model.jnt_range[jnt]
    B[:, _k.BL.LO], B[:, _k.BL.HI] = rng[:, 0] + margin, rng[:, 1] - margin
    B[:, _k.BL.MIN_INERTIA] = np.maximum(model.dof_armature[dof], 1e-3)
    return B, bool(np.any(np.isfinite(tau)))
