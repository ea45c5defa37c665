"""A URDF of the project's ShadowHand, written from the Pinocchio model the retargeter uses.

The project describes its hands in MJCF only (``dextgen_ctrl.scene.hand_xml``); dex-retargeting
loads a URDF. :class:`retargeting.robot_hand.RobotHand` builds the Pinocchio model of that MJCF
(with the root placement MuJoCo gives it), so the URDF here is read off that model, joint by joint:

* one link per joint, whose frame is the joint frame at q = 0, named after the MJCF body the
  joint moves (``robot0:ffmiddle``...); a body whose frame is not its joint's frame gets a fixed
  child link at its placement (none on the ShadowHand);
* the joint origin is Pinocchio's ``jointPlacements`` (parent joint frame -> joint frame), its
  axis the joint model's (``RX``/``RY``/``RZ`` or the unaligned axis);
* every MJCF site (``robot0:S_fftip``, ``palm``...) and every body on the root (``robot0:forearm``)
  becomes a link on a fixed joint, at its frame placement;
* couplings (``q = q_offset + B z``, the tendons ``T_FFJ1c``...) become ``<mimic>`` tags
  (multiplier ``B``, offset ``q_offset``), which dex-retargeting reads into its
  ``MimicJointKinematicAdaptor``;
* limits: an independent joint gets the bounds of ``z`` (its own range intersected with the
  ranges of the joints that mimic it: ``RobotHand.z_lower/z_upper``), a mimic joint its own
  range, so both retargeters search the same box.

:func:`check_urdf` rebuilds the model from the file with ``pin.buildModelFromUrdf`` and compares
every link with the retargeter's frames at random configurations.

``python docs/results/retarget_speed/shadow_urdf.py --out /tmp/dexshadow/shadow_dextgen.urdf``
"""

from __future__ import annotations

import argparse
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

ROOT_LINK = "dextgen_root"  # the retargeter's world frame (the MJCF worldbody)


def _fmt(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _origin(parent: ET.Element, M: pin.SE3) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(M.translation), rpy=_fmt(pin.rpy.matrixToRpy(M.rotation)))


def _axis(jm) -> np.ndarray:
    short = jm.shortname()
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(short[-1])]
    if short == "JointModelRevoluteUnaligned":
        return np.asarray(jm.extract().axis, dtype=float)
    raise NotImplementedError(f"joint model {short} (only revolute joints are written)")


def _fixed(robot_el: ET.Element, name: str, parent: str, child: str, M: pin.SE3) -> None:
    ET.SubElement(robot_el, "link", name=child)
    j = ET.SubElement(robot_el, "joint", name=name, type="fixed")
    _origin(j, M)
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=child)


def urdf_text(robot) -> str:
    """URDF text of a :class:`retargeting.robot_hand.RobotHand` (see module docstring)."""
    model = robot.model
    index = {n: i for i, n in enumerate(robot.joint_names)}
    z_index = {n: k for k, n in enumerate(robot.z_names)}
    el = ET.Element("robot", name=f"dextgen_{robot.name}")
    ET.SubElement(el, "link", name=ROOT_LINK)
    joint_link = {0: ROOT_LINK}
    # the link of every joint: named after its body when the body frame is the joint frame
    bodies = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint > 0:
            bodies.setdefault(f.parentJoint, []).append(f)
    for jid in range(1, model.njoints):
        own = [f for f in bodies.get(jid, []) if f.placement.isIdentity(1e-12)]
        joint_link[jid] = own[0].name if own else f"{model.names[jid]}__joint"
    written = set(joint_link.values())
    for jid in range(1, model.njoints):
        name = model.names[jid]
        i = index[name]
        nz = np.flatnonzero(np.abs(robot.B[i]) > 1e-12)
        ET.SubElement(el, "link", name=joint_link[jid])
        j = ET.SubElement(el, "joint", name=name, type="revolute")
        _origin(j, model.jointPlacements[jid])
        ET.SubElement(j, "parent", link=joint_link[model.parents[jid]])
        ET.SubElement(j, "child", link=joint_link[jid])
        ET.SubElement(j, "axis", xyz=_fmt(_axis(model.joints[jid])))
        if name in z_index:
            lo, hi = robot.z_lower[z_index[name]], robot.z_upper[z_index[name]]
        else:
            lo, hi = robot.q_lower[i], robot.q_upper[i]
            if len(nz) != 1:
                raise NotImplementedError(f"joint {name}: coupled to {len(nz)} coordinates (one master supported)")
            master = robot.z_names[int(nz[0])]
            ET.SubElement(j, "mimic", joint=master, multiplier=f"{robot.B[i, nz[0]]:.17g}",
                          offset=f"{robot.q_offset[i]:.17g}")
        ET.SubElement(j, "limit", lower=f"{lo:.17g}", upper=f"{hi:.17g}", effort="10", velocity="10")
    # bodies not on their joint frame, bodies on the root, and sites: fixed links
    for f in model.frames:
        if f.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) or f.name in written:
            continue
        if f.type == pin.FrameType.BODY and f.parentJoint > 0 and f.placement.isIdentity(1e-12):
            continue
        _fixed(el, f"{f.name}__fixed", joint_link[f.parentJoint], f.name, f.placement)
        written.add(f.name)
    ET.indent(el)
    return ET.tostring(el, encoding="unicode") + "\n"


def write_urdf(robot, path: str) -> str:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(urdf_text(robot))
    return path


def check_urdf(robot, path: str, n: int = 50, seed: int = 0) -> float:
    """Largest distance (m) between the URDF model's links and the retargeter's frames of the
    same name, over ``n`` random configurations (mimic joints set from their masters)."""
    um = pin.buildModelFromUrdf(path)
    ud = um.createData()
    if um.nq != robot.nq:
        raise ValueError(f"{path}: {um.nq} coordinates, the retargeter's hand {robot.nq}")
    names = [f.name for f in robot.model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    ours = [robot.model.getFrameId(nm) for nm in names]
    theirs = [um.getFrameId(nm, pin.FrameType.BODY) for nm in names]
    if max(theirs) >= um.nframes:
        missing = [nm for nm, t in zip(names, theirs) if t >= um.nframes]
        raise ValueError(f"{path}: no link for {missing}")
    perm = [robot.joint_names.index(um.names[j]) for j in range(1, um.njoints)]  # URDF q order -> ours
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n):
        q = robot.q_from_z(robot.random_z(rng))
        a = robot.frame_positions(q, ours)
        pin.framesForwardKinematics(um, ud, q[perm])
        b = np.array([ud.oMf[t].translation for t in theirs])
        worst = max(worst, float(np.max(np.linalg.norm(a - b, axis=1))))
    return worst


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Write (and check) a URDF of a built-in hand from the retargeter's model.")
    p.add_argument("--hand", default="shadow")
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..")))
    from retargeting.robot_hand import RobotHand

    robot = RobotHand.from_hand(args.hand)
    write_urdf(robot, args.out)
    print(f"{args.out}: {robot.nq} joints ({robot.nz} independent); largest link distance to the retargeter's "
          f"frames over 50 random configurations: {check_urdf(robot, args.out):.2e} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
