"""Robot hand model for retargeting: Pinocchio vs MuJoCo, couplings, actuator map."""

import mujoco
import numpy as np
import pytest

from retargeting.hand_source import hand_mjcf
from retargeting.robot_hand import RobotHand


@pytest.fixture(scope="module")
def shadow():
    return RobotHand.from_hand("shadow")


@pytest.mark.parametrize("hand", ["shadow", "barrett", "parallel_jaw"])
def test_fk_matches_mujoco(hand):
    robot = shadow_or(hand)
    rng = np.random.default_rng(0)
    for _ in range(10):
        assert robot.fk_error(robot.q_from_z(robot.random_z(rng))) < 1e-6


def shadow_or(hand, _cache={}):
    if hand not in _cache:
        _cache[hand] = RobotHand.from_hand(hand)
    return _cache[hand]


def test_root_pose_is_corrected():
    """Pinocchio 4.1 drops the pose of a fixed root body; the loader restores it."""
    spec = mujoco.MjSpec.from_string(hand_mjcf("shadow"))
    root = spec.worldbody.first_body()
    root.pos = [0.1, -0.2, 0.3]
    root.quat = [0.0, 0.0, 0.0, 1.0]  # rotated by pi about z
    spec.compile()
    robot = RobotHand(spec.to_xml(), "shadow_moved")
    rng = np.random.default_rng(1)
    tips = [robot.frame_id(n) for n in ("S_fftip", "S_mftip", "S_rftip", "S_lftip", "S_thtip")]
    for _ in range(10):
        q = robot.q_from_z(robot.random_z(rng))
        err = np.linalg.norm(robot.frame_positions(q, tips) - robot.mujoco_frame_positions(q, tips), axis=1)
        assert err.max() < 1e-6


def test_shadow_couplings_from_tendons(shadow):
    m = shadow.mj_model
    deps = {c.dependent.split(":")[-1]: c for c in shadow.couplings}
    assert set(deps) == {"FFJ0", "MFJ0", "RFJ0", "LFJ0"}
    t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "robot0:T_FFJ1c")
    adr = m.tendon_adr[t]
    coef = {m.joint(m.wrap_objid[adr + k]).name: m.wrap_prm[adr + k] for k in range(2)}
    expected = -coef["robot0:FFJ1"] / coef["robot0:FFJ0"]
    assert deps["FFJ0"].master.endswith("FFJ1")
    assert deps["FFJ0"].ratio == pytest.approx(expected)
    assert deps["FFJ0"].ratio == pytest.approx(0.00805 / 0.00705)
    assert shadow.nz == 20 and shadow.nq == 24


def test_equality_couplings():
    barrett = shadow_or("barrett")
    ratio = {c.dependent: (c.master, c.ratio) for c in barrett.couplings}
    assert ratio["f1_dist"][0] == "f1_prox" and ratio["f1_dist"][1] == pytest.approx(1 / 3, rel=1e-4)
    assert ratio["f2_spread"] == ("f1_spread", pytest.approx(1.0))
    jaw = shadow_or("parallel_jaw")
    assert jaw.nz == 1
    q = jaw.q_from_z([0.03])
    assert q[0] == pytest.approx(q[1])


def test_random_configs_respect_limits_and_couplings(shadow):
    rng = np.random.default_rng(2)
    Q = np.array([shadow.q_from_z(z) for z in shadow.random_z(rng, 200)])
    assert np.all(Q >= shadow.q_lower - 1e-12) and np.all(Q <= shadow.q_upper + 1e-12)


def test_actuator_commands_match_mujoco_and_invert(shadow):
    m, d = shadow.mj_model, mujoco.MjData(shadow.mj_model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = shadow.q_from_z(shadow.random_z(rng))
        u = shadow.actuator_commands(q)
        assert np.all(np.abs(u) <= 1.0)
        d.qpos[:] = shadow.mj_qpos(q)
        mujoco.mj_fwdPosition(m, d)
        lo, hi = m.actuator_ctrlrange.T
        np.testing.assert_allclose(u, np.clip(2 * (d.actuator_length - lo) / (hi - lo) - 1, -1, 1), atol=1e-9)
        np.testing.assert_allclose(shadow.q_from_commands(u), q, atol=1e-9)
    lo = shadow.actuator_commands(shadow.q_from_z(shadow.z_lower))
    assert lo[0] == pytest.approx(-1.0)  # wrist at its lower limit -> -1
