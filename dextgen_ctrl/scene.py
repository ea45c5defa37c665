"""Scene assembly: the Franka Panda on a table, carrying one of three hands, and an object.

``load_scene(hand, object=None) -> mujoco.MjModel`` builds everything with
:class:`mujoco.MjSpec` from one description per robot:

* arm: example-robot-data's ``panda.urdf`` (read by :mod:`dextgen_ctrl.urdf`, the same file
  Pinocchio loads), STL collision meshes, DAE visual meshes converted to OBJ once;
* ``parallel_jaw``: the Panda hand and fingers from the same URDF;
* ``barrett``: our MJCF ``robots/barrett/barrett.xml`` (published BH8 kinematics);
* ``shadow``: gymnasium-robotics' ShadowHand (``envs/assets/hand``), from its wrist body on.

World frame: origin at the Panda's base, on the table top (z = 0 is the table surface, the
floor is ``TABLE_HEIGHT`` = 0.75 m below). +x points from the robot over the table.

Every hand is attached to the flange body ``panda_link8`` by a documented mount transform
(:data:`HANDS`); every scene has a site ``palm`` whose +z axis points out of the palm (the
approach direction) and, at the home keyframe, straight down.

Collision filtering (deliberate, for speed): robot geoms (arm and hand) never collide with
each other, except the ShadowHand's own finger pairs; they collide with the table, the floor
and the object. Contacts with the object use ``condim=4`` (torsional friction), as the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from .assets import ROBOTS_DIR, atomic_write_bytes, cache_dir, panda_urdf_path, shadow_hand_dir
from .rotations import matrix_to_quat
from .urdf import add_link_tree, parse_urdf

__all__ = [
    "ARM_HOME",
    "ARM_JOINTS",
    "ARM_ACTUATORS",
    "ARM_TORQUE_LIMITED",
    "CONTROL_PERIOD",
    "ELLIPTIC_CONE",
    "END_STOP_MARGIN",
    "HANDS",
    "HAND_PREFIX",
    "OBJECTS",
    "HandInfo",
    "N_SUBSTEPS",
    "ObjectInfo",
    "TABLE_HEIGHT",
    "TABLE_TOP_Z",
    "TIMESTEP",
    "build_scene_spec",
    "hand_info",
    "hand_spec",
    "hand_xml",
    "load_scene",
    "object_info",
]

#: The control period, owned here and imported by the env, the controller and the scripts:
#: one env step (one controller period) is ``N_SUBSTEPS`` physics steps of ``TIMESTEP``.
TIMESTEP = 0.002  #: physics step (s), the scenes' ``opt.timestep``
N_SUBSTEPS = 20  #: physics steps per env step / control period
CONTROL_PERIOD = N_SUBSTEPS * TIMESTEP  #: one env step / control period (s): 0.04

TABLE_HEIGHT = 0.75  #: floor to table top (m); the world origin is on the table top
TABLE_TOP_Z = 0.0  #: table surface height in the world frame
TABLE_HALF = np.array([0.65, 0.75, 0.025])  #: half sizes of the table top slab
TABLE_CENTER_X = 0.45  #: the table spans x in [-0.20, 1.10], y in [-0.75, 0.75]

ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
ARM_ACTUATORS = tuple(f"panda_act{i}" for i in range(1, 8))
#: Home posture: the Panda's "ready" pose, flange pointing straight down.
ARM_HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
#: Arm joint servos (position actuators): stiffness and damping per joint, N m / rad and
#: N m s / rad, plus motor armature (kg m^2). Tuned so that a 0.1 rad target step settles to
#: < 1 mrad within 0.2 s at any configuration (tests/test_scene.py), with gravity compensation.
ARM_KP = np.array([12000.0, 12000.0, 10000.0, 10000.0, 5000.0, 5000.0, 5000.0])
ARM_KV = np.array([500.0, 500.0, 400.0, 400.0, 150.0, 150.0, 150.0])
ARM_ARMATURE = np.array([0.5, 0.5, 0.5, 0.5, 0.3, 0.3, 0.3])

#: Contact time constant and damping ratio of the parallel-jaw finger pads (solref): two
#: physics steps, the stiffest MuJoCo honours. The friction constraint's velocity correction
#: scales with 1/timeconst; with MuJoCo's default 0.02 s (0.012 s averaged with the object's)
#: the grasped cube crept 1-2 cm out of place during a lift (see robots/README.md).
PAD_SOLREF = (0.004, 1.0)

#: Where an arm joint's end stop engages, inside each end of its range (rad; MuJoCo's joint
#: ``margin``). The stop is compliant: driven into it by the table, a joint gave 3.5 mrad past
#: where it engaged (``tests/test_joint_limits.py``). With this margin the give stays within the
#: datasheet range; the controller keeps 10 mrad from it and brakes 8 mrad from it anyway.
END_STOP_MARGIN = 0.004

#: Hands whose scenes give the arm servos the Panda's joint torque limits (87 N m joints 1-4,
#: 12 N m joints 5-7, the URDF's effort). The Franka Hand: with a rigid arm, every period's
#: joint-target step kicked the palm at 150-280 m/s^2 and threw the 2 kg cube out of the grip.
#: Not the Barrett and Shadow hands: their scripted grasps are tuned on the rigid arm and
#: lean on it (the Barrett's closing fingers push on the table with more than joint 2's 87 N m).
ARM_TORQUE_LIMITED = ("parallel_jaw",)
#: Hands whose scenes use elliptic friction cones with ``impratio`` 10 (friction constraints ten
#: times stiffer than the normal ones): the cube held in the parallel jaw creeps 0.3 mm per 2 s
#: instead of 4 mm (pyramidal), at no measurable cost. Not the Barrett and Shadow hands: there the
#: grasped sphere shifted more (Barrett) and the Shadow pinch held less at 0.03 m per period.
ELLIPTIC_CONE = ("parallel_jaw",)
IMPRATIO = 10.0

# Collision bits: robot geoms have contype ROBOT and no affinity (no robot-robot contact);
# the world (table, floor, object) has contype WORLD and affinity ROBOT|WORLD.
ROBOT_BIT, WORLD_BIT = 2, 1
#: Prefix of every hand element in the scene (joints ``hand/f1_prox``, ...); the palm site is ``palm``.
HAND_PREFIX = "hand/"


@dataclass(frozen=True)
class HandInfo:
    """How a hand is described and mounted."""

    name: str
    root_body: str  #: body of the hand description attached to ``panda_link8``
    mount_pos: tuple[float, float, float]  #: root body position in the flange frame (m)
    mount_quat: tuple[float, float, float, float]  #: root body orientation in the flange frame (wxyz)
    fingertips: tuple[str, ...]  #: site names of the fingertips (in the hand description)
    open_ctrl: dict[str, float] = field(default_factory=dict)  #: actuator -> value at home


HANDS: dict[str, HandInfo] = {
    # URDF panda_hand_joint: -45 deg about the flange z. Palm site = the TCP between the finger pads.
    "parallel_jaw": HandInfo("parallel_jaw", "panda_hand", (0.0, 0.0, 0.0),
                             (float(np.cos(np.pi / 8)), 0.0, 0.0, float(-np.sin(np.pi / 8))),
                             ("left_tip", "right_tip"), {"finger_act": 0.04}),
    # Barrett base frame = flange frame (z along the palm normal).
    "barrett": HandInfo("barrett", "barrett_base", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0),
                        ("f1_tip", "f2_tip", "f3_tip")),
    # ShadowHand on an L-bracket: palm normal (-y of its palm body) along the flange z, fingers
    # along the flange x, the palm site on the flange axis 0.07 m out: R = [[0,0,1],[-1,0,0],[0,-1,0]]
    # (palm-body axes in the flange frame), wrist joint at (-0.079, 0.011, 0.0579) m.
    "shadow": HandInfo("shadow", "robot0:wrist", (-0.079, 0.011, 0.0579), (0.5, -0.5, 0.5, -0.5),
                       ("robot0:S_thtip", "robot0:S_fftip", "robot0:S_mftip", "robot0:S_rftip",
                        "robot0:S_lftip")),
}


@dataclass(frozen=True)
class ObjectInfo:
    name: str
    mass: float
    half_height: float  #: rest height of the centre above the table
    size: tuple[float, ...]  #: MuJoCo geom size (box half sizes, radius, radius + half length)


def object_info(obj: str, hand: str | None = None) -> ObjectInfo:
    """The paper's objects: cube 5 cm 2 kg; sphere r 4 cm 0.5 kg (ShadowHand: r 3.5 cm 0.2 kg);
    cylinder r 4 cm, length 8 cm, 0.5 kg; ``mesh``: a non-convex dumbbell of 0.16 kg."""
    if obj == "cube":
        return ObjectInfo("cube", 2.0, 0.025, (0.025, 0.025, 0.025))
    if obj == "sphere":
        if hand == "shadow":
            return ObjectInfo("sphere", 0.2, 0.035, (0.035,))
        return ObjectInfo("sphere", 0.5, 0.04, (0.04,))
    if obj == "cylinder":
        return ObjectInfo("cylinder", 0.5, 0.04, (0.04, 0.04))
    if obj == "mesh":
        return ObjectInfo("mesh", 0.16, _DUMBBELL_END_R, ())
    raise ValueError(f"unknown object {obj!r}; valid objects: {', '.join(OBJECTS)}")


OBJECTS = ("cube", "sphere", "cylinder", "mesh")
_DUMBBELL_END_R = 0.028  # end-piece radius; handle radius 0.012, centre distance 0.11


def hand_info(hand: str) -> HandInfo:
    if hand not in HANDS:
        raise ValueError(f"unknown hand {hand!r}; valid hands: {', '.join(HANDS)}")
    return HANDS[hand]


# --------------------------------------------------------------------------- hands


def _parallel_jaw_spec() -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    urdf = _panda_urdf()
    bodies = add_link_tree(spec, spec.worldbody, urdf, "panda_hand", stop_links={"panda_hand_tcp"},
                           collision_class={"contype": ROBOT_BIT, "conaffinity": 0},
                           armature={"panda_finger_joint1": 0.5, "panda_finger_joint2": 0.5})
    hand = bodies["panda_hand"]
    hand.add_site(name="palm", pos=[0, 0, 0.1034], size=[0.005, 0, 0], rgba=[1, 0, 0, 0.5], group=4)
    for side, body in (("left", "panda_leftfinger"), ("right", "panda_rightfinger")):
        sgn = 1 if side == "left" else -1
        bodies[body].add_site(name=f"{side}_tip", pos=[0, sgn * 0.00758, 0.04525], size=[0.004, 0, 0],
                              group=4)
        for g in bodies[body].geoms:  # rubber pads: condim 4, high friction, stiff contact
            if g.type == mujoco.mjtGeom.mjGEOM_BOX:
                g.friction = [1.5, 0.01, 0.0001]
                g.condim = 4
                g.solref = list(PAD_SOLREF)
                g.priority = 1  # the pad's parameters, not a solmix average with the object's
    # Fingers coupled symmetrically: joint2 = joint1 (the URDF mimic).
    spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name="finger_coupling",
                      name1="panda_finger_joint2", name2="panda_finger_joint1",
                      data=[0, 1, 0, 0, 0] + [0] * 7, solref=[0.005, 1])
    act = spec.add_actuator(name="finger_act", target="panda_finger_joint1",
                            trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=30000.0, kv=600.0)  # paper: kp = 30000
    act.ctrlrange = [0.0, 0.04]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-140.0, 140.0]  # the real gripper: 70 N continuous per finger, 140 N max
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


def _barrett_spec() -> mujoco.MjSpec:
    path = ROBOTS_DIR / "barrett" / "barrett.xml"
    if not path.is_file():
        raise FileNotFoundError(f"BarrettHand description missing: {path}")
    return mujoco.MjSpec.from_file(str(path))


def _shadow_spec() -> mujoco.MjSpec:
    d = shadow_hand_dir()
    xml = f"""<mujoco model="shadow">
  <compiler angle="radian" meshdir="{d.parent / 'stls' / 'hand'}" texturedir="{d.parent / 'textures'}"/>
  <include file="{d / 'shared.xml'}"/>
  <asset><include file="{d / 'shared_asset.xml'}"/></asset>
  <worldbody><include file="{d / 'robot.xml'}"/></worldbody>
</mujoco>"""
    src = mujoco.MjSpec.from_string(xml)
    for attr in ("nuser_jnt", "nuser_site", "nuser_tendon", "nuser_actuator", "nuser_sensor"):
        setattr(src, attr, -1)
    for el in list(src.joints) + list(src.sites) + list(src.tendons) + list(src.actuators) + list(src.sensors):
        el.userdata = []
    src.njmax = -1
    src.nconmax = -1
    for mesh in src.meshes:  # absolute mesh paths, so to_xml() output loads anywhere
        mesh.file = str(d.parent / "stls" / "hand" / mesh.file)
    src.meshdir = ""
    spec = src
    spec.modelname = "shadow"
    spec.compiler.degree = False
    # The forearm is replaced by the Panda: drop its geoms and place the fixed root bodies so
    # that the wrist body sits at the world origin, identity orientation (the scene attaches
    # the subtree from ``robot0:wrist`` on).
    mount, forearm = spec.body("robot0:hand mount"), spec.body("robot0:forearm")
    for g in list(forearm.geoms):
        spec.delete(g)
    mount.pos = [0.0, -0.01, -0.256]
    mount.quat = [1.0, 0.0, 0.0, 0.0]
    mount.alt.euler = [0.0, 0.0, 0.0]
    # Palm site: centre of the palm surface, z along the palm normal (-y of the palm body),
    # x along the fingers (+z of the palm body).
    palm = spec.body("robot0:palm")
    rot = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # columns: x, y, z of the site
    palm.add_site(name="palm", pos=[0.011, -0.0121, 0.045], quat=matrix_to_quat(rot), size=[0.005, 0, 0],
                  rgba=[1, 0, 0, 0.5], group=4)
    # Distal coupling: the description limits each coupling tendon T_xFJ1c = r0*J0 - r1*J1 to
    # +-1 mm (up to 0.14 rad of slack); an equality on the tendon makes J0 = (r1/r0) J1 exact.
    for finger in ("FF", "MF", "RF", "LF"):
        spec.add_equality(type=mujoco.mjtEq.mjEQ_TENDON, name=f"robot0:{finger}_distal_coupling",
                          name1=f"robot0:T_{finger}J1c", data=[0.0] * 12, solref=[0.004, 1.0])
    # Paper gains: wrist kp = 5, fingers kp = 1 (the description's own values). Fingertip
    # collision capsules get condim 4.
    for a in spec.actuators:
        kp = 5.0 if "WRJ" in a.name else 1.0
        a.gainprm[0] = kp
        a.biasprm[1] = -kp
    return spec


_HAND_BUILDERS = {"parallel_jaw": _parallel_jaw_spec, "barrett": _barrett_spec, "shadow": _shadow_spec}


def hand_spec(hand: str) -> mujoco.MjSpec:
    """The hand alone, its root body at the world origin (identity pose), with actuators,
    couplings, the ``palm`` site and fingertip sites. The scene attaches this same spec."""
    hand_info(hand)
    return _HAND_BUILDERS[hand]()


def hand_xml(hand: str) -> str:
    """MJCF text of :func:`hand_spec` (absolute mesh paths): what Pinocchio loads."""
    spec = hand_spec(hand)
    spec.compile()
    return spec.to_xml()


@lru_cache(maxsize=1)
def _panda_urdf():
    return parse_urdf(panda_urdf_path())


# --------------------------------------------------------------------------- objects


def _dumbbell_pieces() -> list[Path]:
    """Convex pieces of the ``mesh`` object (two rounded ends and a handle), as OBJ files."""
    import trimesh

    out = cache_dir() / "objects" / "dumbbell_v1"
    files = [out / f"piece{i}.obj" for i in range(3)]
    if all(f.is_file() for f in files):
        return files
    ends = [trimesh.creation.icosphere(subdivisions=2, radius=_DUMBBELL_END_R) for _ in range(2)]
    ends[0].apply_translation([-0.055, 0, 0])
    ends[1].apply_translation([0.055, 0, 0])
    handle = trimesh.creation.cylinder(radius=0.012, height=0.09, sections=24)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    for f, m in zip(files, [ends[0], handle, ends[1]]):
        atomic_write_bytes(f, m.export(file_type="obj").encode())
    return files


def _add_object(spec: mujoco.MjSpec, obj: str, hand: str) -> None:
    info = object_info(obj, hand)
    body = spec.worldbody.add_body(name="object", pos=[0.55, 0.0, TABLE_TOP_Z + info.half_height])
    body.add_freejoint(name="object_joint")
    common = dict(contype=WORLD_BIT, conaffinity=WORLD_BIT | ROBOT_BIT, condim=4,
                  friction=[1.0, 0.005, 0.0001], rgba=[0.85, 0.3, 0.2, 1.0])
    if obj == "cube":
        body.add_geom(name="object_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(info.size), mass=info.mass,
                      **common)
    elif obj == "sphere":
        body.add_geom(name="object_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[info.size[0], 0, 0],
                      mass=info.mass, **common)
    elif obj == "cylinder":
        body.add_geom(name="object_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[*info.size, 0],
                      mass=info.mass, **common)
    else:  # mesh: several convex pieces, density chosen for the total mass
        import trimesh

        files = _dumbbell_pieces()
        volume = sum(trimesh.load(str(f)).volume for f in files)
        density = info.mass / volume
        for i, f in enumerate(files):
            spec.add_mesh(name=f"object_piece{i}", file=str(f))
            body.add_geom(name="object_geom" if i == 0 else f"object_geom{i}", type=mujoco.mjtGeom.mjGEOM_MESH,
                          meshname=f"object_piece{i}", density=density, **common)
    body.add_site(name="object_site", size=[0.005, 0, 0], rgba=[0, 1, 0, 0.5], group=4)


# --------------------------------------------------------------------------- scene


def _world(spec: mujoco.MjSpec) -> None:
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.stat.center = [0.45, 0.0, 0.2]
    spec.stat.extent = 1.2
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3], width=512, height=512)
    spec.add_material(name="grid", textures=["", "grid"], texrepeat=[8, 8], reflectance=0.1)
    spec.add_texture(name="skybox", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.6, 0.7, 0.8], rgb2=[0.1, 0.1, 0.15],
                     width=256, height=256)
    wb = spec.worldbody
    wb.add_light(name="key", pos=[0.5, -0.5, 1.5], dir=[0, 0.3, -1], diffuse=[0.7, 0.7, 0.7], castshadow=True)
    wb.add_light(name="fill", pos=[-0.5, 0.5, 1.5], dir=[0.5, -0.3, -1], diffuse=[0.3, 0.3, 0.3],
                 castshadow=False)
    world = dict(contype=WORLD_BIT, conaffinity=WORLD_BIT | ROBOT_BIT)
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], pos=[0, 0, -TABLE_HEIGHT],
                material="grid", **world)
    wb.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TABLE_HALF),
                pos=[TABLE_CENTER_X, 0, TABLE_TOP_Z - TABLE_HALF[2]], rgba=[0.55, 0.42, 0.3, 1],
                friction=[1.0, 0.005, 0.0001], **world)
    for sx in (-1, 1):
        for sy in (-1, 1):
            wb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, (TABLE_HEIGHT - 0.05) / 2],
                        pos=[TABLE_CENTER_X + sx * (TABLE_HALF[0] - 0.05), sy * (TABLE_HALF[1] - 0.05),
                             -TABLE_HEIGHT / 2 - 0.025],
                        rgba=[0.4, 0.3, 0.2, 1], contype=0, conaffinity=0, group=1)
    for name, pos, target in (("front", (1.5, 0.0, 0.85), (0.4, 0.0, 0.3)),
                              ("side", (0.5, -1.3, 0.75), (0.45, 0.0, 0.3)),
                              ("close", (0.95, -0.45, 0.45), (0.5, 0.0, 0.1))):
        wb.add_camera(name=name, pos=list(pos), xyaxes=_look_at(np.array(pos), np.array(target)), fovy=45)


def _look_at(pos: np.ndarray, target: np.ndarray) -> list[float]:
    """Camera ``xyaxes`` looking from ``pos`` at ``target`` with the world z up."""
    fwd = (target - pos) / np.linalg.norm(target - pos)
    x = np.cross(fwd, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, fwd)
    return [*x, *y]


def _arm(spec: mujoco.MjSpec, torque_limits: bool) -> mujoco.MjsBody:
    urdf = _panda_urdf()
    armature = {j: a for j, a in zip(ARM_JOINTS, ARM_ARMATURE)}
    bodies = add_link_tree(spec, spec.worldbody, urdf, "panda_link0", stop_links={"panda_hand"},
                           collision_class={"contype": ROBOT_BIT, "conaffinity": 0}, armature=armature)
    for name, body in bodies.items():
        body.gravcomp = 1.0
    for i, (j, a) in enumerate(zip(ARM_JOINTS, ARM_ACTUATORS)):
        act = spec.add_actuator(name=a, target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=float(ARM_KP[i]), kv=float(ARM_KV[i]))
        lo, hi = urdf.joints[j].lower, urdf.joints[j].upper
        act.ctrlrange = [lo, hi]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        # The Panda's joint torque limits (the URDF's effort: 87 N m joints 1-4, 12 N m joints
        # 5-7). Without them a period's joint-target step (the controller writes one target per
        # 0.04 s) is answered by kp * step: hundreds of N m, a 15-30 g kick of the palm.
        effort = urdf.joints[j].effort
        if torque_limits and effort > 0:
            act.forcerange = [-effort, effort]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        # A stiff end stop (2 physics steps) instead of MuJoCo's soft default (0.02 s): a
        # torque-limited servo cannot always stop the joint before its range ends (9 mrad past),
        # and a hand pressed into the table pushes a joint past it (Barrett 15 mrad). Even the
        # stiff stop gives way (3.5 mrad when the table drives a joint into it), so it engages
        # END_STOP_MARGIN inside the range: its give ends within the Panda's datasheet limits.
        spec.joint(j).solref_limit = [0.004, 1.0]
        spec.joint(j).margin = END_STOP_MARGIN
    return bodies["panda_link8"]


def _robot_collisions(spec: mujoco.MjSpec, keep_pairs: bool) -> None:
    """Robot geoms: contype ROBOT_BIT, no affinity; collide only with the world and the object."""
    for g in spec.geoms:
        if g.name in ("floor", "table") or g.name.startswith("object"):
            continue
        if g.contype == 0 and g.conaffinity == 0:
            continue
        g.contype = ROBOT_BIT
        g.conaffinity = 0
    if not keep_pairs:
        for p in list(spec.pairs):
            spec.delete(p)


def build_scene_spec(hand: str, object: str | None = None) -> mujoco.MjSpec:  # noqa: A002
    """The scene as an editable :class:`mujoco.MjSpec` (see :func:`load_scene`)."""
    info = hand_info(hand)
    if object is not None and object not in OBJECTS:
        raise ValueError(f"unknown object {object!r}; valid objects: {', '.join(OBJECTS)}")
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = f"dextgen_{hand}" + (f"_{object}" if object else "")
    _world(spec)
    if hand in ELLIPTIC_CONE:
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = IMPRATIO
    flange = _arm(spec, torque_limits=hand in ARM_TORQUE_LIMITED)
    hspec = hand_spec(hand)
    mount = flange.add_frame(pos=list(info.mount_pos), quat=list(info.mount_quat))
    mount.attach_body(hspec.body(info.root_body), HAND_PREFIX, "")
    root = spec.body(HAND_PREFIX + info.root_body)  # at identity in the hand's own frame
    root.pos = [0.0, 0.0, 0.0]
    root.quat = [1.0, 0.0, 0.0, 0.0]
    spec.site(HAND_PREFIX + "palm").name = "palm"
    if hand == "shadow":
        # The L-bracket that holds the ShadowHand's wrist on the flange (visual + collision).
        for k, (size, pos) in enumerate((([0.05, 0.025, 0.005], [-0.04, 0.0, 0.005]),
                                         ([0.005, 0.025, 0.03], [-0.085, 0.0, 0.03]))):
            flange.add_geom(name=f"shadow_bracket{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=size, pos=pos,
                            rgba=[0.2, 0.2, 0.2, 1], density=0)
    for body in spec.bodies:  # the robot's own weight is compensated (as the Panda's controller does)
        if body.name != "world":
            body.gravcomp = 1.0
    _robot_collisions(spec, keep_pairs=(hand == "shadow"))
    if object is not None:
        _add_object(spec, object, hand)
    return spec


def load_scene(hand: str, object: str | None = None) -> mujoco.MjModel:  # noqa: A002
    """Compile the scene: Panda + ``hand`` (+ free body ``object``) on the table.

    The model has a keyframe ``home``: the arm's ready pose (palm pointing down), the hand
    open, the object at rest on the table at (0.55, 0). Raises ``ValueError`` for unknown names.
    """
    spec = build_scene_spec(hand, object)
    model = spec.compile()  # sizes of qpos and ctrl for the keyframe
    _add_home_key(spec, model, hand)
    return spec.compile()


def _add_home_key(spec: mujoco.MjSpec, model: mujoco.MjModel, hand: str) -> None:
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    ctrl = np.zeros(model.nu)
    for j, q in zip(ARM_JOINTS, ARM_HOME):
        qpos[model.joint(j).qposadr[0]] = q
    for a, q in zip(ARM_ACTUATORS, ARM_HOME):
        ctrl[model.actuator(a).id] = q
    for name, v in hand_info(hand).open_ctrl.items():
        aid = model.actuator(HAND_PREFIX + name).id
        ctrl[aid] = v
        if model.actuator_trntype[aid] == mujoco.mjtTrn.mjTRN_JOINT:
            jid = model.actuator_trnid[aid, 0]
            qpos[model.jnt_qposadr[jid]] = v
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    # Satisfy the joint equality couplings at the keyframe.
    for e in range(model.neq):
        if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT and model.eq_obj2id[e] >= 0:
            j1, j2 = model.eq_obj1id[e], model.eq_obj2id[e]
            c = model.eq_data[e, :5]
            x = qpos[model.jnt_qposadr[j2]]
            qpos[model.jnt_qposadr[j1]] = c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3 + c[4] * x**4
    spec.add_key(name="home", qpos=qpos.tolist(), ctrl=ctrl.tolist())
