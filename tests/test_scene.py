"""Scenes: kinematics against Pinocchio, couplings, objects, stability, arm tracking."""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from dextgen_ctrl import scene
from dextgen_ctrl.assets import panda_urdf_path

HANDS = tuple(scene.HANDS)


@lru_cache(maxsize=None)
def model_of(hand: str, obj: str | None = None) -> mujoco.MjModel:
    return scene.load_scene(hand, obj)


def arm_indices(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    jids = np.array([model.joint(j).id for j in scene.ARM_JOINTS])
    aids = np.array([model.actuator(a).id for a in scene.ARM_ACTUATORS])
    return jids, model.jnt_qposadr[jids], aids


# ----------------------------------------------------------------------------- kinematics


@pytest.mark.parametrize("hand", HANDS)
def test_panda_flange_matches_pinocchio(hand: str) -> None:
    """example-robot-data's URDF in Pinocchio vs the assembled MuJoCo scene: panda_link8 pose."""
    pmodel = pin.buildModelFromUrdf(str(panda_urdf_path()))
    pdata = pmodel.createData()
    fid = pmodel.getFrameId("panda_link8")
    model = model_of(hand)
    data = mujoco.MjData(model)
    jids, qadr, _ = arm_indices(model)
    lo, hi = model.jnt_range[jids].T
    rng = np.random.default_rng(0)
    bid = model.body("panda_link8").id
    worst_p, worst_r = 0.0, 0.0
    for _ in range(200):
        q = rng.uniform(lo, hi)
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        qp = pin.neutral(pmodel)
        for i, j in enumerate(scene.ARM_JOINTS):
            qp[pmodel.joints[pmodel.getJointId(j)].idx_q] = q[i]
        pin.framesForwardKinematics(pmodel, pdata, qp)
        oMf = pdata.oMf[fid]
        worst_p = max(worst_p, np.linalg.norm(oMf.translation - data.xpos[bid]))
        rel = oMf.rotation.T @ data.xmat[bid].reshape(3, 3)
        worst_r = max(worst_r, np.linalg.norm(pin.log3(rel)))
    assert worst_p < 1e-6 and worst_r < 1e-6, (worst_p, worst_r)


@pytest.mark.parametrize("hand", HANDS)
def test_hand_fingertips_match_pinocchio(hand: str) -> None:
    """The hand description exported with MjSpec.to_xml(), loaded by Pinocchio (root pose
    corrected), agrees with MuJoCo on every fingertip at random hand configurations."""
    from retargeting import robot_hand
    rh = robot_hand.RobotHand.from_hand(hand)
    spec = scene.hand_spec(hand)
    model = spec.compile()
    data = mujoco.MjData(model)
    pmodel = rh.model
    pdata = pmodel.createData()
    tips = scene.hand_info(hand).fingertips
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(50):
        qp = pin.randomConfiguration(pmodel)
        # Same joint values on the MuJoCo side, by joint name.
        for jid in range(1, pmodel.njoints):
            name = pmodel.names[jid]
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = qp[pmodel.joints[jid].idx_q]
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pmodel, pdata, qp)
        for t in tips:
            fid = pmodel.getFrameId(t, pin.FrameType.OP_FRAME)
            worst = max(worst, np.linalg.norm(pdata.oMf[fid].translation - data.site(t).xpos))
    assert worst < 1e-6, worst
    assert rng is not None


# ----------------------------------------------------------------------------- couplings


def settle(model: mujoco.MjModel, ctrl_hand: dict[str, float], steps: int = 1500) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for name, v in ctrl_hand.items():
        data.ctrl[model.actuator(scene.HAND_PREFIX + name).id] = v
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return data


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_barrett_couplings_hold_in_simulation(seed: int) -> None:
    model = model_of("barrett")
    rng = np.random.default_rng(seed)
    cmd = {"spread": rng.uniform(0, np.pi / 2), "f1_prox": rng.uniform(0, 1.2),
           "f2_prox": rng.uniform(0, 1.2), "f3_prox": rng.uniform(0, 1.2)}
    data = settle(model, cmd)
    q = lambda j: data.joint(scene.HAND_PREFIX + j).qpos[0]  # noqa: E731
    for f in (1, 2, 3):
        assert abs(q(f"f{f}_dist") - q(f"f{f}_prox") / 3) < 1e-3
        assert abs(q(f"f{f}_prox") - cmd[f"f{f}_prox"]) < 0.05  # the servo reached its target
    assert abs(q("f1_spread") - q("f2_spread")) < 1e-3
    assert abs(q("f1_spread") - cmd["spread"]) < 0.05


def test_shadow_distal_joints_coupled_in_simulation() -> None:
    model = model_of("shadow")
    rng = np.random.default_rng(0)
    cmd = {}
    for a in range(model.nu):
        name = model.actuator(a).name
        if name.startswith(scene.HAND_PREFIX):
            lo, hi = model.actuator_ctrlrange[a]
            cmd[name[len(scene.HAND_PREFIX):]] = rng.uniform(lo, hi)
    data = settle(model, cmd)
    for f in ("FF", "MF", "RF", "LF"):
        tendon = model.tendon(f"{scene.HAND_PREFIX}robot0:T_{f}J1c")
        adr = model.tendon_adr[tendon.id]
        coefs = {model.wrap_objid[adr + k]: model.wrap_prm[adr + k] for k in range(model.tendon_num[tendon.id])}
        j0 = model.joint(f"{scene.HAND_PREFIX}robot0:{f}J0")
        j1 = model.joint(f"{scene.HAND_PREFIX}robot0:{f}J1")
        ratio = -coefs[j1.id] / coefs[j0.id]
        q0, q1 = data.qpos[j0.qposadr[0]], data.qpos[j1.qposadr[0]]
        assert q1 > 0.05  # the finger actually flexed
        assert abs(q0 - ratio * q1) < 1e-3, (f, q0, q1, ratio)


def test_parallel_jaw_fingers_symmetric() -> None:
    model = model_of("parallel_jaw", "cube")
    for target in (0.04, 0.02, 0.0):
        data = settle(model, {"finger_act": target}, steps=500)
        q1 = data.joint("hand/panda_finger_joint1").qpos[0]
        q2 = data.joint("hand/panda_finger_joint2").qpos[0]
        assert abs(q1 - q2) < 1e-4
        assert abs(q1 - target) < 2e-3


# ----------------------------------------------------------------------------- objects & stability


@pytest.mark.parametrize(
    "hand,obj,mass",
    [("parallel_jaw", "cube", 2.0), ("barrett", "sphere", 0.5), ("shadow", "sphere", 0.2),
     ("barrett", "cylinder", 0.5), ("parallel_jaw", "mesh", 0.16)],
)
def test_object_mass_and_size(hand: str, obj: str, mass: float) -> None:
    model = model_of(hand, obj)
    body = model.body("object")
    assert body.mass[0] == pytest.approx(mass, rel=1e-6)
    gid = model.geom("object_geom").id
    if obj == "cube":
        np.testing.assert_allclose(model.geom_size[gid], [0.025] * 3)
    elif obj == "sphere":
        assert model.geom_size[gid][0] == pytest.approx(0.035 if hand == "shadow" else 0.04)
    elif obj == "cylinder":
        np.testing.assert_allclose(model.geom_size[gid][:2], [0.04, 0.04])
    else:  # non-convex: several convex mesh pieces
        pieces = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body.id]
        assert len(pieces) >= 3
        assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in pieces)
    assert model.geom_condim[gid] == 4
    assert model.body("object").jntnum[0] == 1
    assert model.jnt_type[model.body("object").jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE


@pytest.mark.parametrize("hand", HANDS)
@pytest.mark.parametrize("obj", [None, *scene.OBJECTS])
def test_scene_is_stable_from_home(hand: str, obj: str | None) -> None:
    model = model_of(hand, obj)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    palm0 = None
    for i in range(1000):
        mujoco.mj_step(model, data)
        if i == 0:
            palm0 = data.site("palm").xpos.copy()
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert data.warning.number.sum() == 0
    assert np.linalg.norm(data.site("palm").xpos - palm0) < 2e-3  # the arm holds its pose
    if obj is not None:  # the object rests on the table
        assert abs(data.body("object").xpos[2] - scene.object_info(obj, hand).half_height) < 5e-3


def test_palm_site_faces_down_at_home() -> None:
    for hand in HANDS:
        model = model_of(hand)
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_kinematics(model, data)
        z = data.site("palm").xmat.reshape(3, 3)[:, 2]
        np.testing.assert_allclose(z, [0, 0, -1], atol=1e-6)
        assert 0.3 < data.site("palm").xpos[2] < 0.7


def test_unknown_names_raise_with_valid_list() -> None:
    with pytest.raises(ValueError, match="valid hands: parallel_jaw, barrett, shadow"):
        scene.load_scene("allegro")
    with pytest.raises(ValueError, match="valid objects: cube, sphere, cylinder, mesh"):
        scene.load_scene("barrett", "banana")


# ----------------------------------------------------------------------------- arm tracking


@pytest.mark.parametrize("hand", HANDS)
def test_arm_joint_step_settles_within_0p2s(hand: str) -> None:
    """A 0.1 rad step of each joint target settles to < 1 mrad within 0.2 s, no overshoot
    beyond 1 mrad, at random collision-free configurations."""
    model = model_of(hand)
    jids, qadr, aids = arm_indices(model)
    lo, hi = model.jnt_range[jids].T
    rng = np.random.default_rng(3)
    data = mujoco.MjData(model)
    trial = mujoco.MjData(model)
    n_ok = 0
    while n_ok < 4:
        mujoco.mj_resetDataKeyframe(model, data, 0)
        q0 = rng.uniform(lo + 0.15, hi - 0.25)
        data.qpos[qadr] = q0
        data.ctrl[aids] = q0
        for _ in range(50):
            mujoco.mj_step(model, data)
        if data.ncon:
            continue
        samples = []
        for k in range(7):
            mujoco.mj_copyData(trial, model, data)
            target = data.ctrl[aids].copy()
            target[k] += 0.1
            trial.ctrl[aids] = target
            err, contact = [], False
            for _ in range(100):
                mujoco.mj_step(model, trial)
                err.append(trial.qpos[qadr[k]] - target[k])
                contact |= trial.ncon > 0
            if contact:
                break
            samples.append((abs(err[-1]), max(err)))
        if len(samples) < 7:
            continue
        n_ok += 1
        for k, (final, overshoot) in enumerate(samples):
            assert final < 1e-3, (hand, k, final)
            assert overshoot < 1e-3, (hand, k, overshoot)


# ----------------------------------------------------------------------------- CLI summary


@pytest.mark.parametrize("hand", HANDS)
@pytest.mark.parametrize("obj", scene.OBJECTS)
def test_scene_summary_every_combination(hand: str, obj: str) -> None:
    from dextgen.cli import scene_summary

    s = scene_summary(hand, obj)
    model = model_of(hand, obj)
    assert (s["nq"], s["nv"], s["nu"]) == (model.nq, model.nv, model.nu)
    assert len(s["joints"]) == model.njnt and "object_joint" in s["joints"]
    assert set(scene.ARM_ACTUATORS) <= set(s["actuators"])
    assert s["masses_kg"]["object"] == pytest.approx(scene.object_info(obj, hand).mass)
    assert s["masses_kg"]["total"] == pytest.approx(
        s["masses_kg"]["arm"] + s["masses_kg"]["hand"] + s["masses_kg"]["object"], rel=1e-9)
    assert s["palm_home"]["position"][2] > 0.3
