"""Tests of our BarrettHand BH8 model, robots/barrett/barrett.xml.

The forward-kinematics reference below is written from the D-H table in shared/BARRETT.md
(modified/Craig convention, rows a, alpha, d, theta), independently of the XML.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

XML = Path(__file__).parents[1] / "robots" / "barrett" / "barrett.xml"

# D-H values chosen (see robots/barrett/README.md), metres and radians.
AW, A1, DW, A2, A3, D3 = 0.025, 0.050, 0.076, 0.070, 0.050, 0.0095
PHI2, PHI3 = 0.0, np.deg2rad(42.0)
R_SIGN = {1: -1.0, 2: 1.0, 3: 0.0}
J_SIGN = {1: 1.0, 2: 1.0, 3: -1.0}
PROX_MAX, DIST_MAX, SPREAD_MAX = 2.44346, 0.8377, np.pi
FINGERS = (1, 2, 3)


# ----------------------------------------------------------------------------- helpers
def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _tx(a: float) -> np.ndarray:
    t = np.eye(4)
    t[0, 3] = a
    return t


def _tz(d: float) -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = d
    return t


def _dh(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Modified D-H link transform Rx(alpha) Tx(a) Rz(theta) Tz(d)."""
    return _rx(alpha) @ _tx(a) @ _rz(theta) @ _tz(d)


def dh_frames(finger: int, spread: float, prox: float, dist: float) -> list[np.ndarray]:
    """Frames 1..4 (spread axis, flex axis, distal axis, fingertip) in the flange frame."""
    r, j = R_SIGN[finger], J_SIGN[finger]
    rows = [
        (r * AW, 0.0, DW, r * spread - j * np.pi / 2),
        (A1, np.pi / 2, 0.0, prox + PHI2),
        (A2, 0.0, 0.0, dist + PHI3),
        (A3, -np.pi / 2, D3, 0.0),
    ]
    t, frames = np.eye(4), []
    for row in rows:
        t = t @ _dh(*row)
        frames.append(t.copy())
    return frames


def load() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(XML))
    return model, mujoco.MjData(model)


def qadr(model: mujoco.MjModel, joint: str, prefix: str = "") -> int:
    return int(model.joint(prefix + joint).qposadr[0])


def settle(model: mujoco.MjModel, data: mujoco.MjData, ctrl: dict[str, float],
           seconds: float, prefix: str = "") -> None:
    for name, value in ctrl.items():
        data.actuator(prefix + name).ctrl[0] = value
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, data)


def assert_couplings(model: mujoco.MjModel, data: mujoco.MjData, prefix: str = "",
                     tol: float = 1e-3) -> None:
    q = data.qpos
    assert abs(q[qadr(model, "f1_spread", prefix)] - q[qadr(model, "f2_spread", prefix)]) < tol
    for f in FINGERS:
        prox, dist = q[qadr(model, f"f{f}_prox", prefix)], q[qadr(model, f"f{f}_dist", prefix)]
        assert abs(dist - prox / 3.0) < tol, (f, prox, dist)


def radial(p: np.ndarray) -> float:
    return float(np.hypot(p[0], p[1]))


# ----------------------------------------------------------------------------- structure
def test_names_ranges_and_actuators() -> None:
    model, _ = load()
    joints = ["f1_spread", "f1_prox", "f1_dist", "f2_spread", "f2_prox", "f2_dist",
              "f3_prox", "f3_dist"]
    assert sorted(model.joint(i).name for i in range(model.njnt)) == sorted(joints)
    assert model.nq == 8 and model.nu == 4 and model.neq == 4
    for j in joints:
        assert model.joint(j).type[0] == mujoco.mjtJoint.mjJNT_HINGE
        hi = {"spread": SPREAD_MAX, "prox": PROX_MAX, "dist": DIST_MAX}[j.split("_")[1]]
        np.testing.assert_allclose(model.joint(j).range, [0.0, hi], atol=1e-6)
    for name, joint in [("spread", "f1_spread"), ("f1_prox", "f1_prox"),
                        ("f2_prox", "f2_prox"), ("f3_prox", "f3_prox")]:
        act = model.actuator(name)
        assert model.joint(int(act.trnid[0])).name == joint
        assert act.gainprm[0] == pytest.approx(200.0)
        assert act.biasprm[1] == pytest.approx(-200.0)
        np.testing.assert_allclose(act.ctrlrange, model.joint(joint).range)
        assert act.forcelimited[0] and act.forcerange[1] > 0
    for s in ["palm"] + [f"f{f}_{k}" for f in FINGERS for k in ("knuckle", "prox", "tip")]:
        model.site(s)  # raises KeyError when missing
    root = model.body("barrett_base")
    assert root.parentid[0] == 0 and root.jntnum[0] == 0
    np.testing.assert_allclose(root.pos, 0.0)
    np.testing.assert_allclose(root.quat, [1, 0, 0, 0])
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_palm_site_at_palm_surface() -> None:
    model, data = load()
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("palm").xpos, [0, 0, 0.080], atol=1e-12)
    np.testing.assert_allclose(data.site("palm").xmat.reshape(3, 3), np.eye(3), atol=1e-12)
    plate = model.geom("palm_plate")
    assert plate.pos[2] + plate.size[2] == pytest.approx(0.080)


# ----------------------------------------------------------------------------- kinematics
def test_dh_forward_kinematics_matches_sites() -> None:
    model, data = load()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1])  # no coupling needed
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for f in FINGERS:
            spread = q[qadr(model, f"f{f}_spread")] if f != 3 else rng.uniform(0, np.pi)
            frames = dh_frames(f, spread, q[qadr(model, f"f{f}_prox")], q[qadr(model, f"f{f}_dist")])
            for site, frame in zip((f"f{f}_knuckle", f"f{f}_prox", f"f{f}_tip"), frames[1:]):
                np.testing.assert_allclose(data.site(site).xpos, frame[:3, 3], atol=1e-6)
            np.testing.assert_allclose(data.site(f"f{f}_tip").xmat.reshape(3, 3), frames[3][:3, :3],
                                       atol=1e-6)


def test_dh_reference_sanity() -> None:
    """The reference itself: flex axes at the published places, open hand is flat."""
    for f, y in [(1, -A1), (2, -A1), (3, A1)]:
        x = {1: -AW, 2: AW, 3: 0.0}[f]
        np.testing.assert_allclose(dh_frames(f, 0, 0, 0)[1][:3, 3], [x, y, DW], atol=1e-12)
        # distal joint straight out at the flex height
        np.testing.assert_allclose(dh_frames(f, 0, 0, 0)[2][:3, 3], [x, np.sign(y) * (A1 + A2), DW],
                                   atol=1e-12)


def test_closing_moves_tips_toward_palm_axis() -> None:
    model, data = load()
    mujoco.mj_forward(model, data)
    open_tips = {f: data.site(f"f{f}_tip").xpos.copy() for f in FINGERS}
    settle(model, data, {"spread": 0.0, "f1_prox": 1.2, "f2_prox": 1.2, "f3_prox": 1.2}, 1.0)
    palm_z = data.site("palm").xpos[2]
    for f in FINGERS:
        assert data.qpos[qadr(model, f"f{f}_prox")] == pytest.approx(1.2, abs=0.01)
        tip = data.site(f"f{f}_tip").xpos
        assert radial(tip) < radial(open_tips[f]) - 0.05
        assert tip[2] > palm_z + 0.05  # tips rise above the palm
    # F1/F2 oppose F3 across the palm at spread 0
    assert data.site("f1_tip").xpos[1] < 0 < data.site("f3_tip").xpos[1]


def test_spread_moves_f1_f2_mirror_symmetric() -> None:
    model, data = load()
    settle(model, data, {"spread": np.pi / 2}, 1.0)
    assert data.qpos[qadr(model, "f1_spread")] == pytest.approx(np.pi / 2, abs=0.01)
    t1, t2 = data.site("f1_tip").xpos, data.site("f2_tip").xpos
    np.testing.assert_allclose(t1 * [-1, 1, 1], t2, atol=1e-3)  # mirror in x = 0
    assert t1[0] < -0.1 and t2[0] > 0.1  # at pi/2 the fingers point along -x / +x


# ----------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("spread,prox", [(0.0, 1.0), (0.0, 2.0), (0.7, 1.4), (np.pi / 2, 0.4), (2.5, 1.6)])
def test_couplings_hold_after_settling(spread: float, prox: float) -> None:
    model, data = load()
    settle(model, data, {"spread": spread, "f1_prox": prox, "f2_prox": prox * 0.8,
                         "f3_prox": prox * 1.1}, 1.5)
    assert_couplings(model, data)
    assert data.qpos[qadr(model, "f1_spread")] == pytest.approx(spread, abs=0.01)
    assert data.qpos[qadr(model, "f1_prox")] == pytest.approx(prox, abs=0.01)


def test_finger_closes_within_a_second_without_overshoot() -> None:
    model, data = load()
    adr, peak = qadr(model, "f3_prox"), 0.0
    data.actuator("f3_prox").ctrl[0] = 2.0
    for _ in range(500):  # 1 s
        mujoco.mj_step(model, data)
        peak = max(peak, data.qpos[adr])
    assert data.qpos[adr] == pytest.approx(2.0, abs=0.01)
    assert peak < 2.0 + 0.01


def test_masses() -> None:
    model, _ = load()
    expected = {"barrett_base": 0.506, "palm_frame": 0.0}
    for f in FINGERS:
        expected[f"f{f}_middle_link"] = 0.062
        expected[f"f{f}_distal_link"] = 0.041
    for f in (1, 2):
        expected[f"f{f}_knuckle_link"] = 0.141
    assert model.nbody - 1 == len(expected)  # no other bodies (world excluded)
    for body, mass in expected.items():
        assert model.body(body).mass[0] == pytest.approx(mass, abs=1e-9), body
    assert model.body("barrett_base").subtreemass[0] == pytest.approx(1.097, abs=1e-9)
    np.testing.assert_allclose(model.body("barrett_base").ipos, [0, 0.005, 0.0367], atol=1e-9)


def test_random_commands_are_stable() -> None:
    model, data = load()
    rng = np.random.default_rng(3)
    lo, hi = model.actuator_ctrlrange.T
    for step in range(1000):
        if step % 50 == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    assert all(w.number == 0 for w in data.warning)
    assert np.all(data.qpos >= model.jnt_range[:, 0] - 0.02)
    assert np.all(data.qpos <= model.jnt_range[:, 1] + 0.02)


def test_open_hand_has_no_self_contacts() -> None:
    model, data = load()
    for spread in (0.0, np.pi / 2, np.pi):
        mujoco.mj_resetData(model, data)
        data.qpos[qadr(model, "f1_spread")] = data.qpos[qadr(model, "f2_spread")] = spread
        mujoco.mj_forward(model, data)
        assert data.ncon == 0, spread


# ----------------------------------------------------------------------------- attach
def test_attach_with_prefix_keeps_couplings() -> None:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002  # the parent's options win on attach; match the hand's
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    mount = spec.worldbody.add_body(name="mount", pos=[0.1, -0.2, 0.5])
    mount.add_joint(name="mount_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    mount.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], mass=1.0)
    quat = np.array([np.cos(0.5), np.sin(0.5), 0, 0])  # 1 rad about x
    frame = mount.add_frame(pos=[0, 0, 0.1], quat=quat)
    hand = mujoco.MjSpec.from_file(str(XML))
    frame.attach_body(hand.body("barrett_base"), "barrett/", "")
    model = spec.compile()
    data = mujoco.MjData(model)
    p = "barrett/"
    assert model.neq == 4 and model.nu == 4 and model.njnt == 9
    assert model.nexclude == 3  # palm-knuckle exclusions travel with the hand
    eq_joints = {(model.joint(int(model.eq_obj1id[i])).name, model.joint(int(model.eq_obj2id[i])).name)
                 for i in range(model.neq)}
    assert (p + "f2_spread", p + "f1_spread") in eq_joints
    assert all((p + f"f{f}_dist", p + f"f{f}_prox") in eq_joints for f in FINGERS)
    assert model.joint(int(model.actuator(p + "spread").trnid[0])).name == p + "f1_spread"
    # the hand frame is the attachment frame: DH kinematics hold relative to it
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    origin = np.array([0.1, -0.2, 0.6])
    tip = dh_frames(3, 0, 0, 0)[3][:3, 3]
    np.testing.assert_allclose(data.site(p + "f3_tip").xpos, origin + rot @ tip, atol=1e-9)
    settle(model, data, {"spread": 1.0, "f1_prox": 1.5, "f2_prox": 0.5, "f3_prox": 2.2}, 1.5, p)
    assert_couplings(model, data, p)
    assert data.qpos[qadr(model, "f1_spread", p)] == pytest.approx(1.0, abs=0.01)
    assert all(w.number == 0 for w in data.warning)


# ----------------------------------------------------------------------------- pinocchio
def test_pinocchio_loads_and_agrees() -> None:
    import pinocchio as pin
    model, data = load()
    pmodel = pin.buildModelFromMJCF(str(XML))
    pdata = pmodel.createData()
    assert pmodel.nq == model.nq
    assert sum(i.mass for i in pmodel.inertias) == pytest.approx(1.097, abs=1e-9)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1])
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pq = np.zeros(pmodel.nq)
        for j in range(1, pmodel.njoints):
            pq[pmodel.joints[j].idx_q] = q[qadr(model, pmodel.names[j])]
        pin.framesForwardKinematics(pmodel, pdata, pq)
        for site in ["palm"] + [f"f{f}_{k}" for f in FINGERS for k in ("knuckle", "prox", "tip")]:
            placement = pdata.oMf[pmodel.getFrameId(site, pin.FrameType.OP_FRAME)]
            np.testing.assert_allclose(placement.translation, data.site(site).xpos, atol=1e-9)
            np.testing.assert_allclose(placement.rotation, data.site(site).xmat.reshape(3, 3),
                                       atol=1e-9)
