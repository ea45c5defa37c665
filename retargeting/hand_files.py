"""A robot hand given by files: a model (MJCF or URDF) and a correspondence (YAML).

The correspondence file says which robot frame stands for which human keypoint
(:class:`retargeting.correspondence.Correspondence`)::

    format_version: 1
    hand: my_hand              # the name written into the eigengrasp file
    mode: chain                # or pinch (two links: the thumb-index gap)
    palm_site: palm            # body or site whose z axis is the palm normal (palmar side)
    links:                     # keypoint (MANO order, 0..20), robot frame, weight >= 0, role
      - {keypoint: 4, frame: thumb_tip, weight: 1.0, role: tip}
    chains:                    # bone-length scaling, keypoints of links, root first
      - [1, 2, 4]

The built-in hands ship theirs as ``robots/<hand>/retarget.yaml``. Every field is checked, and
with a model every frame must exist in it: an error names the file, the field and what was
expected, before anything is written.

A URDF model is read by :mod:`dextgen_ctrl.urdf` (the reader the Panda uses); its ``mimic``
joints become joint equalities and every other joint gets a position servo over its range
(URDF has no actuators), so the eigengrasps are over its joints.
"""

from __future__ import annotations

import math
import os
from typing import Any

from retargeting.correspondence import Correspondence, Link
from retargeting.files import read_data_file
from retargeting.keypoints import N_KEYPOINTS

FORMAT_VERSION = 1
ROLES = ("wrist", "base", "knuckle", "middle", "distal", "tip")
_FIELDS = ("format_version", "hand", "mode", "palm_site", "links", "chains")


def _fail(path: str, field: str, what: str) -> ValueError:
    return ValueError(f"{path}: field '{field}': {what}")


def _keypoint(path: str, field: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < N_KEYPOINTS:
        raise _fail(path, field, f"expected a human keypoint, an integer 0..{N_KEYPOINTS - 1} "
                    f"(MANO order, retargeting/keypoints.py), got {v!r}")
    return v


def parse_correspondence(data: Any, path: str) -> Correspondence:
    """A :class:`Correspondence` of the parsed YAML ``data`` (``path`` names it in errors)."""
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping with fields {', '.join(_FIELDS)}, got {type(data).__name__}")
    unknown = [k for k in data if k not in _FIELDS]
    if unknown:
        raise _fail(path, str(unknown[0]), f"unknown field (expected {', '.join(_FIELDS)})")
    if data.get("format_version") != FORMAT_VERSION:
        raise _fail(path, "format_version", f"expected {FORMAT_VERSION}, got {data.get('format_version')!r}")
    hand = data.get("hand")
    if not isinstance(hand, str) or not hand.strip():
        raise _fail(path, "hand", f"expected the hand's name (a string), got {hand!r}")
    mode = data.get("mode", "chain")
    if mode not in ("chain", "pinch"):
        raise _fail(path, "mode", f"expected 'chain' or 'pinch', got {mode!r}")
    palm = data.get("palm_site", "palm")
    if not isinstance(palm, str) or not palm:
        raise _fail(path, "palm_site", f"expected a body or site name, got {palm!r}")
    rows = data.get("links")
    if not isinstance(rows, list) or not rows:
        raise _fail(path, "links", "expected a non-empty list of {keypoint, frame, weight, role}")
    links = []
    for i, row in enumerate(rows):
        where = f"links[{i}]"
        if not isinstance(row, dict):
            raise _fail(path, where, f"expected a mapping with keypoint, frame, weight, role, got {row!r}")
        extra = [k for k in row if k not in ("keypoint", "frame", "weight", "role")]
        if extra:
            raise _fail(path, f"{where}.{extra[0]}", "unknown field (expected keypoint, frame, weight, role)")
        k = _keypoint(path, f"{where}.keypoint", row.get("keypoint"))
        frame = row.get("frame")
        if not isinstance(frame, str) or not frame:
            raise _fail(path, f"{where}.frame", f"expected a robot body or site name, got {frame!r}")
        w = row.get("weight")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w < 0:
            raise _fail(path, f"{where}.weight", f"expected a finite weight >= 0, got {w!r}")
        role = row.get("role")
        if role not in ROLES:
            raise _fail(path, f"{where}.role", f"expected one of {', '.join(ROLES)}, got {role!r}")
        if any(lk.keypoint == k for lk in links):
            raise _fail(path, f"{where}.keypoint", f"keypoint {k} has a frame already")
        links.append(Link(k, frame, float(w), role))
    if sum(lk.weight for lk in links) <= 0:
        raise _fail(path, "links", "every weight is 0: the IK would have nothing to match")
    if mode == "pinch" and len(links) != 2:
        raise _fail(path, "links", f"mode pinch takes exactly 2 links (thumb and index tip), got {len(links)}")
    chains_in = data.get("chains", [])
    if not isinstance(chains_in, list):
        raise _fail(path, "chains", f"expected a list of keypoint lists, got {chains_in!r}")
    known = {lk.keypoint for lk in links}
    chains = []
    for i, c in enumerate(chains_in):
        if not isinstance(c, list) or len(c) < 2:
            raise _fail(path, f"chains[{i}]", f"expected a list of at least 2 keypoints, got {c!r}")
        for j, k in enumerate(c):
            _keypoint(path, f"chains[{i}][{j}]", k)
            if k not in known:
                raise _fail(path, f"chains[{i}][{j}]", f"keypoint {k} has no link (links have {sorted(known)})")
        chains.append(tuple(c))
    if mode == "chain" and not chains:
        raise _fail(path, "chains", "mode chain needs at least one chain")
    return Correspondence(hand=hand.strip(), links=tuple(links), chains=tuple(chains), palm_site=palm, mode=mode)


def read_correspondence(path: str, robot=None) -> Correspondence:
    """The correspondence file ``path`` (see module docstring); with ``robot`` (a
    :class:`~retargeting.robot_hand.RobotHand`) its frames are checked against the model."""
    import yaml

    data = read_data_file(path, yaml.safe_load, yaml.YAMLError, "YAML", "no such correspondence file")
    table = parse_correspondence(data, path)
    if robot is not None:
        check_frames(table, robot, path)
    return table


def check_frames(table: Correspondence, robot, path: str) -> None:
    """Every frame of ``table`` (and its palm site, in chain mode) exists in ``robot``'s model."""
    for i, lk in enumerate(table.links):
        if not robot.has_frame(lk.frame):
            raise _fail(path, f"links[{i}].frame", f"unknown frame {lk.frame!r}: the hand model has no body or "
                        f"site named like it ({_some_frames(robot)})")
    if table.mode == "chain" and not robot.has_frame(table.palm_site):
        raise _fail(path, "palm_site", f"unknown frame {table.palm_site!r}: the hand model has no body or site "
                    f"named like it ({_some_frames(robot)})")


def _some_frames(robot, n: int = 12) -> str:
    import pinocchio as pin

    names = [f.name for f in robot.model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    more = f", ... {len(names) - n} more" if len(names) > n else ""
    return "it has " + ", ".join(names[:n]) + more


def builtin_path(hand: str) -> str:
    """``robots/<hand>/retarget.yaml``, the correspondence file of a built-in hand."""
    from dextgen_ctrl.assets import ROBOTS_DIR

    return str(ROBOTS_DIR / hand / "retarget.yaml")


def read_hand_model(path: str) -> str:
    """MJCF text of the hand model file ``path``: an MJCF (``.xml``) as it is, a URDF
    (``.urdf``, or an XML whose root is ``<robot>``) converted (see module docstring). Relative
    mesh paths are resolved against the file's folder."""
    import xml.etree.ElementTree as ET

    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such hand model file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ValueError(f"{path}: not an XML file (MJCF or URDF expected: {e})") from None
    if root.tag == "robot":
        return _urdf_to_mjcf(path)
    if root.tag != "mujoco":
        raise ValueError(f"{path}: root element <{root.tag}>, expected <mujoco> (MJCF) or <robot> (URDF)")
    import mujoco

    try:
        spec = mujoco.MjSpec.from_file(os.path.abspath(path))  # (resolves its includes and asset paths)
        spec.compile()
    except Exception as e:  # (MuJoCo raises ValueError with its own message)
        raise ValueError(f"{path}: MuJoCo cannot load it ({e})") from None
    return spec.to_xml()


def _urdf_to_mjcf(path: str) -> str:
    import xml.etree.ElementTree as ET
    from pathlib import Path

    import mujoco
    import numpy as np

    from dextgen_ctrl.urdf import add_link_tree, parse_urdf

    try:
        urdf = parse_urdf(Path(path))
    except Exception as e:
        raise ValueError(f"{path}: cannot read the URDF ({e})") from None
    children = {j.child for j in urdf.joints.values()}
    roots = [name for name in urdf.links if name not in children]
    if len(roots) != 1:
        raise ValueError(f"{path}: expected one root link, found {roots}")
    spec = mujoco.MjSpec()
    spec.modelname = Path(path).stem
    add_link_tree(spec, spec.worldbody, urdf, roots[0], visual_meshes=False)
    moving = [j for j in urdf.joints.values() if j.kind in ("revolute", "prismatic", "continuous")]
    mimic = {}  # joint -> (multiplier, offset) of its <mimic>
    for el in ET.parse(path).getroot().iter("joint"):
        m = el.find("mimic")
        if m is not None:
            mimic[el.get("name")] = (float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0)))
    for j in moving:
        if j.mimic:
            m = urdf.joints.get(j.mimic)
            if m is None:
                raise ValueError(f"{path}: joint {j.name!r} mimics {j.mimic!r}, which is not a joint")
            eq = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=j.name, name2=j.mimic)
            mult, off = mimic.get(j.name, (1.0, 0.0))
            eq.data[:5] = np.array([off, mult, 0.0, 0.0, 0.0])
            continue
        lo, hi = (j.lower, j.upper) if j.kind != "continuous" else (-np.pi, np.pi)
        if not hi > lo:
            raise ValueError(f"{path}: joint {j.name!r} has no range (lower {lo}, upper {hi}); a servo needs one")
        a = spec.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=10.0)
        a.ctrlrange = [lo, hi]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    try:
        spec.compile()
    except Exception as e:
        raise ValueError(f"{path}: MuJoCo cannot compile the converted URDF ({e})") from None
    return spec.to_xml()


def correspondence(hand: str) -> Correspondence:
    """The correspondence of a built-in hand: its file ``robots/<hand>/retarget.yaml``
    (:mod:`retargeting.hand_files`), read once."""
    from retargeting.hand_source import hand_names

    if hand not in hand_names():
        raise ValueError(f"no correspondence table for hand {hand!r}; known: {', '.join(hand_names())} "
                         f"(another hand: a model file and a correspondence file, see retargeting/hand_files.py)")
    if hand not in _TABLES:
        _TABLES[hand] = read_correspondence(builtin_path(hand))
    return _TABLES[hand]


_TABLES: dict[str, Correspondence] = {}
