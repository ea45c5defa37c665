"""A small URDF reader that builds MuJoCo bodies with :class:`mujoco.MjSpec`.

We read example-robot-data's ``panda.urdf`` ourselves (instead of MuJoCo's URDF importer)
so that the same file gives MuJoCo and Pinocchio the same kinematics and inertias, and so
that collision meshes (STL) and visual meshes (DAE converted to OBJ) both come along.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from .assets import MeshPart, resolve_package_uri, visual_mesh_parts
from .rotations import euler_to_matrix, matrix_to_quat

__all__ = ["UrdfGeom", "UrdfJoint", "UrdfLink", "Urdf", "parse_urdf", "add_link_tree"]


def _origin(el: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    """(pos, wxyz quat) of an URDF ``<origin>`` (rpy = fixed-axis roll, pitch, yaw)."""
    if el is None:
        return np.zeros(3), np.array([1.0, 0, 0, 0])
    xyz = np.array([float(v) for v in el.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in el.get("rpy", "0 0 0").split()])
    return xyz, matrix_to_quat(euler_to_matrix(rpy))


@dataclass
class UrdfGeom:
    kind: str  # "mesh", "box", "cylinder", "sphere"
    pos: np.ndarray
    quat: np.ndarray
    size: np.ndarray | None = None
    mesh: Path | None = None


@dataclass
class UrdfLink:
    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros(6))  # ixx iyy izz ixy ixz iyz
    visuals: list[UrdfGeom] = field(default_factory=list)
    collisions: list[UrdfGeom] = field(default_factory=list)


@dataclass
class UrdfJoint:
    name: str
    kind: str  # revolute, prismatic, fixed, continuous
    parent: str
    child: str
    pos: np.ndarray
    quat: np.ndarray
    axis: np.ndarray
    lower: float = 0.0
    upper: float = 0.0
    velocity: float = 0.0
    effort: float = 0.0
    damping: float = 0.0
    mimic: str | None = None


@dataclass
class Urdf:
    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]

    def child_joints(self, link: str) -> list[UrdfJoint]:
        return [j for j in self.joints.values() if j.parent == link]

    def parent_joint(self, link: str) -> UrdfJoint | None:
        for j in self.joints.values():
            if j.child == link:
                return j
        return None


def _geom(el: ET.Element) -> UrdfGeom:
    pos, quat = _origin(el.find("origin"))
    g = el.find("geometry")
    if g is None or len(g) == 0:
        raise ValueError("URDF geometry without shape")
    shape = g[0]
    if shape.tag == "mesh":
        return UrdfGeom("mesh", pos, quat, mesh=resolve_package_uri(shape.get("filename", "")))
    if shape.tag == "box":
        return UrdfGeom("box", pos, quat, size=np.array([float(v) for v in shape.get("size").split()]) / 2)
    if shape.tag == "cylinder":
        return UrdfGeom("cylinder", pos, quat,
                        size=np.array([float(shape.get("radius")), float(shape.get("length")) / 2]))
    if shape.tag == "sphere":
        return UrdfGeom("sphere", pos, quat, size=np.array([float(shape.get("radius"))]))
    raise ValueError(f"unsupported URDF geometry <{shape.tag}>")


def parse_urdf(path: Path) -> Urdf:
    """Parse links (inertia, visual and collision geometry) and joints of a URDF file."""
    root = ET.parse(path).getroot()
    links: dict[str, UrdfLink] = {}
    for el in root.findall("link"):
        link = UrdfLink(el.get("name"))
        inert = el.find("inertial")
        if inert is not None:
            link.com, link.inertia_quat = _origin(inert.find("origin"))
            link.mass = float(inert.find("mass").get("value"))
            i = inert.find("inertia")
            link.inertia = np.array([float(i.get(k, 0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")])
        link.visuals = [_geom(v) for v in el.findall("visual")]
        link.collisions = [_geom(c) for c in el.findall("collision")]
        links[link.name] = link
    joints: dict[str, UrdfJoint] = {}
    for el in root.findall("joint"):
        pos, quat = _origin(el.find("origin"))
        axis_el = el.find("axis")
        axis = np.array([float(v) for v in axis_el.get("xyz").split()]) if axis_el is not None else np.array([1.0, 0, 0])
        lim = el.find("limit")
        dyn = el.find("dynamics")
        mimic = el.find("mimic")
        joints[el.get("name")] = UrdfJoint(
            name=el.get("name"), kind=el.get("type"),
            parent=el.find("parent").get("link"), child=el.find("child").get("link"),
            pos=pos, quat=quat, axis=axis,
            lower=float(lim.get("lower", 0)) if lim is not None else 0.0,
            upper=float(lim.get("upper", 0)) if lim is not None else 0.0,
            velocity=float(lim.get("velocity", 0)) if lim is not None else 0.0,
            effort=float(lim.get("effort", 0)) if lim is not None else 0.0,
            damping=float(dyn.get("damping", 0)) if dyn is not None else 0.0,
            mimic=mimic.get("joint") if mimic is not None else None,
        )
    return Urdf(links, joints)


def _add_geoms(spec: mujoco.MjSpec, body: mujoco.MjsBody, link: UrdfLink, *, collision_class: dict,
               visual_meshes: bool) -> None:
    for k, g in enumerate(link.collisions):
        geom = body.add_geom(name=f"{link.name}_collision{k}", pos=g.pos, quat=g.quat, group=3, **collision_class)
        if g.kind == "mesh":
            mname = f"{link.name}_collision{k}"
            spec.add_mesh(name=mname, file=str(g.mesh))
            geom.type = mujoco.mjtGeom.mjGEOM_MESH
            geom.meshname = mname
        else:
            geom.type = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                         "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}[g.kind]
            size = np.zeros(3)
            size[: len(g.size)] = g.size
            geom.size = size
        geom.rgba = [0.5, 0.5, 0.5, 1.0]
    for k, g in enumerate(link.visuals):
        if g.kind != "mesh":
            continue
        stl = None
        if link.collisions and link.collisions[0].kind == "mesh":
            stl = link.collisions[0].mesh
        parts = visual_mesh_parts(g.mesh, stl) if (visual_meshes and g.mesh.suffix.lower() == ".dae") else \
            [MeshPart(stl or g.mesh, (0.9, 0.9, 0.9, 1.0))]
        for p, part in enumerate(parts):
            mname = f"{link.name}_visual{k}_{p}"
            spec.add_mesh(name=mname, file=str(part.file))
            body.add_geom(name=mname, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mname, pos=g.pos, quat=g.quat,
                          contype=0, conaffinity=0, group=2, density=0, rgba=list(part.rgba))


def add_link_tree(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody | mujoco.MjsFrame,
    urdf: Urdf,
    root_link: str,
    *,
    stop_links: set[str] = frozenset(),
    collision_class: dict | None = None,
    visual_meshes: bool = True,
    armature: dict[str, float] | None = None,
    root_pos: np.ndarray | None = None,
    root_quat: np.ndarray | None = None,
) -> dict[str, mujoco.MjsBody]:
    """Add ``root_link`` and its descendants (not past ``stop_links``) under ``parent``.

    Fixed URDF joints become child bodies without joints; revolute/prismatic joints become
    hinge/slide joints with the URDF limits and damping. Returns the bodies by link name.
    """
    collision_class = collision_class or {}
    armature = armature or {}
    bodies: dict[str, mujoco.MjsBody] = {}

    def add(link_name: str, into, pos, quat, joint: UrdfJoint | None) -> None:
        link = urdf.links[link_name]
        body = into.add_body(name=link_name, pos=pos, quat=quat)
        if link.mass > 0:
            body.mass = link.mass
            body.ipos = link.com
            body.iquat = link.inertia_quat
            body.fullinertia = link.inertia
            body.explicitinertial = True
        if joint is not None and joint.kind in ("revolute", "prismatic", "continuous"):
            jt = mujoco.mjtJoint.mjJNT_HINGE if joint.kind != "prismatic" else mujoco.mjtJoint.mjJNT_SLIDE
            j = body.add_joint(name=joint.name, type=jt, axis=joint.axis, damping=joint.damping,
                               armature=armature.get(joint.name, 0.0))
            if joint.kind != "continuous":
                j.range = [joint.lower, joint.upper]
                j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        _add_geoms(spec, body, link, collision_class=collision_class, visual_meshes=visual_meshes)
        bodies[link_name] = body
        for cj in urdf.child_joints(link_name):
            if cj.child in stop_links:
                continue
            add(cj.child, body, cj.pos, cj.quat, cj)

    add(root_link, parent,
        np.zeros(3) if root_pos is None else root_pos,
        np.array([1.0, 0, 0, 0]) if root_quat is None else root_quat, None)
    return bodies
