"""The Panda and its hand as a Pinocchio model, for the Pink palm-pose controller.

:func:`build_pin_robot` builds, from the descriptions the scenes use:

* the arm from example-robot-data's ``panda.urdf`` (``pin.buildModelFromUrdf``, the file
  :mod:`dextgen_ctrl.scene` reads for MuJoCo); the parallel jaw is that URDF's own hand;
* the Barrett and Shadow hands from :func:`dextgen_ctrl.scene.hand_xml` (``pin.buildModelFromMJCF``),
  appended at the flange ``panda_link8`` with the scene's mount transform (:data:`.scene.HANDS`).
  Pinocchio 4.1's MJCF parser drops the pose of a fixed root body (the ShadowHand's forearm
  chain) and misses sites placed by default classes: each joint hanging from the universe and
  each body and site frame is re-placed from MuJoCo's own reading of the same text at q = 0;
* a frame ``palm`` where the scenes have their ``palm`` site;
* the geometry of the table-clearance limit: the same collision geoms (hand geoms and arm links
  from ``panda_link2``), shapes and mesh vertices, and the same table top as the MuJoCo
  controller's IK model (:func:`dextgen_ctrl.controller.build_ik_model`), each attached to the
  Pinocchio frame of its body.

MuJoCo is used here as a file reader only, once, at construction; the controller's loop runs on
Pinocchio alone. ``tests/test_pink_controller.py`` checks the palm frame against MuJoCo.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np
import pinocchio as pin

from .assets import panda_urdf_path
from .scene import ARM_JOINTS, HAND_PREFIX, hand_info, hand_spec, hand_xml, load_scene

__all__ = ["PinRobot", "TableGeometry", "build_pin_robot", "mj_pose", "model_from_mjcf", "mujoco_qpos_addresses"]

_FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")


@dataclass(frozen=True)
class TableGeometry:
    """The table-clearance geoms on Pinocchio frames, in the arrays :func:`.ik_kernel.table_rows` reads."""

    frame: np.ndarray  #: (n,) Pinocchio frame id of each geom's body
    pos: np.ndarray  #: (n, 3) geom position in its body frame
    rot: np.ndarray  #: (n, 3, 3) geom orientation in its body frame
    gtype: np.ndarray  #: (n,) MuJoCo geom type (sphere, capsule, cylinder, box, mesh)
    size: np.ndarray  #: (n, 3) MuJoCo geom size
    rbound: np.ndarray  #: (n,) bounding-sphere radius about the geom centre
    vert_adr: np.ndarray  #: (n,) first vertex of a mesh geom in ``verts``
    vert_num: np.ndarray  #: (n,) its vertex count (0: not a mesh)
    verts: np.ndarray  #: (m, 3) mesh vertices in their geom frames
    ancestor: np.ndarray  #: (n, 7) bool: arm joint j moves geom k
    table: np.ndarray  #: (TL.SIZE,) the table top and extent (:data:`.ik_kernel.TL`); gain etc. set by the limit
    mj_geoms: tuple[int, ...]  #: the geoms' ids in :func:`.controller.build_ik_model` (for tests)


@dataclass(frozen=True)
class PinRobot:
    """A Pinocchio model of the Panda with ``hand`` and what the Pink controller needs of it."""

    hand: str
    model: pin.Model  #: arm joints first (q[:7], v[:7]), then the hand's joints
    palm_frame: int  #: id of frame ``palm``
    hand_joints: tuple[str, ...]  #: hand joint names in q order (after the arm's 7)
    q_home: np.ndarray  #: the scene's ``home`` keyframe (arm ready pose, hand open), Pinocchio order
    table: TableGeometry


def mj_pose(m: mujoco.MjModel, d: mujoco.MjData, kind: str, name: str) -> pin.SE3 | None:
    """World pose of MuJoCo body or site (``kind``) ``name`` in ``d``; ``None`` if there is none."""
    obj = mujoco.mjtObj.mjOBJ_BODY if kind == "body" else mujoco.mjtObj.mjOBJ_SITE
    i = mujoco.mj_name2id(m, obj, name)
    if i < 0:
        return None
    if kind == "body":
        return pin.SE3(d.xmat[i].reshape(3, 3).copy(), d.xpos[i].copy())
    return pin.SE3(d.site_xmat[i].reshape(3, 3).copy(), d.site_xpos[i].copy())


def model_from_mjcf(xml: str, m: mujoco.MjModel | None = None, d: mujoco.MjData | None = None) -> pin.Model:
    """Pinocchio's model of MJCF text, with MuJoCo's kinematics at q = 0.

    Pinocchio 4.1's MJCF parser drops the pose of the fixed root body: each joint hanging from
    the universe gets the correction ``T_mujoco * T_pinocchio^-1`` of its body frame, and then
    every body and site frame its placement on its joint from MuJoCo (which also repairs sites
    whose position comes from a default class, which the parser misses). ``m``, ``d``: the
    MuJoCo model of the same text (built when not given; ``d.qpos`` is set to 0)."""
    fd, path = tempfile.mkstemp(suffix=".xml", prefix="dextgen_pin_")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(xml)
        model = pin.buildModelFromMJCF(path)
    finally:
        os.unlink(path)
    if m is None:
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
    d.qpos[:] = 0.0
    mujoco.mj_kinematics(m, d)  # (hinge and slide joints only: qpos 0 is the zero configuration)
    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.framesForwardKinematics(model, data, q0)
    for jid in range(1, model.njoints):
        if model.parents[jid] != 0:
            continue
        for fid, frame in enumerate(model.frames):
            if frame.parentJoint == jid and frame.type == pin.FrameType.BODY:
                target = mj_pose(m, d, "body", frame.name)
                if target is not None:
                    model.jointPlacements[jid] = target * data.oMf[fid].inverse() * model.jointPlacements[jid]
                    break
    pin.forwardKinematics(model, data, q0)
    for fid, frame in enumerate(model.frames):
        if frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            continue
        target = mj_pose(m, d, "body" if frame.type == pin.FrameType.BODY else "site", frame.name)
        if target is not None:
            frame.placement = data.oMi[frame.parentJoint].inverse() * target
            model.frames[fid] = frame
    return model


def _hand_from_mjcf(hand: str) -> pin.Model:
    """The hand alone (:func:`model_from_mjcf`), its sites renamed where a joint has the name."""
    model = model_from_mjcf(hand_xml(hand))
    # a site named as a joint (the Barrett's f1_prox) makes the name ambiguous for appendModel
    joint_names = set(model.names)
    for fid, frame in enumerate(model.frames):
        if frame.type == pin.FrameType.OP_FRAME and frame.name in joint_names:
            frame.name = frame.name + "_site"
            model.frames[fid] = frame
    return model


def _add_urdf_palm(model: pin.Model, hand: str) -> None:
    """Frame ``palm`` on the URDF hand body, where :func:`.scene.hand_spec` puts the site."""
    m = hand_spec(hand).compile()
    s = m.site("palm")
    body = m.body(int(m.site_bodyid[s.id])).name
    parent = model.getFrameId(body, pin.FrameType.BODY)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.site_quat[s.id])
    local = pin.SE3(rot.reshape(3, 3), m.site_pos[s.id].copy())
    pf = model.frames[parent]
    model.addFrame(pin.Frame("palm", pf.parentJoint, parent, pf.placement * local, pin.FrameType.OP_FRAME))


def _kinematic_model(hand: str) -> pin.Model:
    urdf = pin.buildModelFromUrdf(str(panda_urdf_path()))
    if hand == "parallel_jaw":
        _add_urdf_palm(urdf, hand)
        return urdf
    fingers = [urdf.getJointId(n) for n in _FINGER_JOINTS]
    arm = pin.buildReducedModel(urdf, fingers, pin.neutral(urdf))
    info = hand_info(hand)
    w, x, y, z = info.mount_quat
    mount = pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), np.array(info.mount_pos, float))
    return pin.appendModel(arm, _hand_from_mjcf(hand), arm.getFrameId("panda_link8"), mount)


def _pin_frame_of_body(model: pin.Model, mj_body: str) -> int:
    name = mj_body[len(HAND_PREFIX):] if mj_body.startswith(HAND_PREFIX) else mj_body
    fid = model.getFrameId(name, pin.FrameType.BODY)
    if fid >= model.nframes:
        raise ValueError(f"no Pinocchio body frame {name!r} for MuJoCo body {mj_body!r}")
    return fid


def _table_geometry(model: pin.Model, hand: str) -> TableGeometry:
    """The MuJoCo controller's table-limit geoms (same selection) on Pinocchio frames."""
    from .ik_model import build_ik_model
    from .table_limit import table_box, table_limit_geoms

    ik = build_ik_model(hand)
    geoms = table_limit_geoms(ik)
    frames = np.array([_pin_frame_of_body(model, ik.body(ik.geom_bodyid[g]).name) for g in geoms], dtype=np.int64)
    rot = np.zeros((len(geoms), 9))
    for i, g in enumerate(geoms):
        mujoco.mju_quat2Mat(rot[i], ik.geom_quat[g])
    gtype = ik.geom_type[geoms].astype(np.int64)
    mesh = [int(ik.geom_dataid[g]) if gtype[i] == int(mujoco.mjtGeom.mjGEOM_MESH) else -1
            for i, g in enumerate(geoms)]
    verts = [ik.mesh_vert[ik.mesh_vertadr[i]:ik.mesh_vertadr[i] + ik.mesh_vertnum[i]] for i in mesh if i >= 0]
    nums = np.array([ik.mesh_vertnum[i] if i >= 0 else 0 for i in mesh], dtype=np.int64)
    # which of the 7 arm joints move each geom (Pinocchio's supports of its parent joint)
    arm_ids = [model.getJointId(j) for j in ARM_JOINTS]
    ancestor = np.zeros((len(geoms), 7), dtype=np.bool_)
    for i, f in enumerate(frames):
        support = set(model.supports[model.frames[int(f)].parentJoint])
        ancestor[i] = [j in support for j in arm_ids]
    t = ik.geom("table").id
    if not (int(ik.geom_type[t]) == int(mujoco.mjtGeom.mjGEOM_BOX) and int(ik.geom_bodyid[t]) == 0
            and np.allclose(ik.geom_quat[t], [1, 0, 0, 0])):
        raise NotImplementedError("the table limit needs an axis-aligned box table in the world body")
    table = table_box(ik, t)
    return TableGeometry(
        frame=frames, pos=ik.geom_pos[geoms].copy(), rot=rot.reshape(-1, 3, 3), gtype=gtype,
        size=ik.geom_size[geoms].copy(), rbound=ik.geom_rbound[geoms].copy(),
        vert_adr=np.concatenate([[0], np.cumsum(nums)[:-1]]).astype(np.int64), vert_num=nums,
        verts=np.concatenate(verts).astype(np.float64) if verts else np.zeros((0, 3)),
        ancestor=ancestor, table=table, mj_geoms=tuple(geoms))


def mujoco_qpos_addresses(robot: PinRobot, mj_model: mujoco.MjModel) -> np.ndarray:
    """For each Pinocchio coordinate, the ``qpos`` address of the same joint in a scene model
    (arm joints by name, hand joints as ``hand/<name>``)."""
    out = np.zeros(robot.model.nq, dtype=np.int64)
    for jid in range(1, robot.model.njoints):
        name = robot.model.names[jid]
        mj_name = name if name in ARM_JOINTS else HAND_PREFIX + name
        out[robot.model.joints[jid].idx_q] = mj_model.joint(mj_name).qposadr[0]
    return out


@lru_cache(maxsize=4)
def _cached(hand: str) -> PinRobot:
    model = _kinematic_model(hand)
    for i, name in enumerate(ARM_JOINTS):  # the controller indexes the arm as q[:7], v[:7]
        jid = model.getJointId(name)
        if model.joints[jid].idx_q != i or model.joints[jid].idx_v != i or model.joints[jid].shortname() != "JointModelRZ":
            raise NotImplementedError(f"arm joint {name!r} must be coordinate {i}, a revolute joint about z")
    palm = model.getFrameId("palm")
    if palm >= model.nframes:
        raise ValueError(f"hand {hand!r}: no frame 'palm' in the Pinocchio model")
    scene = load_scene(hand)
    robot = PinRobot(hand, model, palm, tuple(model.names[j] for j in range(8, model.njoints)), np.zeros(model.nq),
                     _table_geometry(model, hand))
    robot.q_home[:] = scene.key("home").qpos[mujoco_qpos_addresses(robot, scene)]
    robot.q_home.setflags(write=False)
    return robot


def build_pin_robot(hand: str) -> PinRobot:
    """The Pinocchio Panda with ``hand`` (``parallel_jaw``, ``barrett``, ``shadow``); see the module doc.

    The returned object is shared between callers (built once per hand): its model must not be edited.
    """
    hand_info(hand)
    return _cached(hand)
