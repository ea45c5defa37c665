"""PalmPoseController: IK convergence, limits, rate limits, the fast QP path, speed."""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import dataclasses
import time
from functools import lru_cache

import mujoco
import numpy as np
import pytest

from benchmarks.ik import sample_palm_target, track
from dextgen_ctrl.controller import (CONTROL_PERIOD, MIN_PALM_HEIGHT, PANDA_VELOCITY_LIMITS, ControllerParams,
                                     PalmPoseController)
from dextgen_ctrl.rotations import geodesic_angle, random_rotation, rotation_about
from dextgen_ctrl.scene import ARM_JOINTS, load_scene

HANDS = ("parallel_jaw", "barrett", "shadow")


@lru_cache(maxsize=None)
def model_of(hand: str) -> mujoco.MjModel:
    return load_scene(hand)


def make(hand: str, params: ControllerParams | None = None) -> tuple[mujoco.MjModel, mujoco.MjData, PalmPoseController]:
    model = model_of(hand)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return model, data, PalmPoseController(model, data, hand, params)


def arm_qpos(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    return np.array([data.qpos[model.joint(j).qposadr[0]] for j in ARM_JOINTS])


def ik_only_step(model: mujoco.MjModel, data: mujoco.MjData, ctrl: PalmPoseController) -> np.ndarray:
    """One period with a perfect servo: the arm is placed at the joint targets."""
    q = ctrl.step()
    data.qpos[ctrl._qadr] = ctrl.q_des
    mujoco.mj_kinematics(model, data)
    return q


@pytest.mark.parametrize("hand", HANDS)
def test_tracks_random_reachable_targets_with_physics(hand: str) -> None:
    """Palm within 5 mm and 0.05 rad within 25 periods, with physics (8 targets per hand)."""
    model, data, ctrl = make(hand)
    rng = np.random.default_rng(1)
    for _ in range(8):
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_forward(model, data)
        ctrl.reset()
        pos, rot = sample_palm_target(rng, ctrl)
        r = track(ctrl, pos, rot)
        assert r["reached"] is not None and r["reached"] <= 25, (hand, pos, r)
        assert r["pos_err"] < 0.005 and r["rot_err"] < 0.05, r


def test_limits_under_1000_random_targets_ik_only() -> None:
    """Absurd targets (far, inside the table, any orientation): joint targets stay inside the
    limits, never NaN, per-period joint steps within the velocity limits."""
    model, data, ctrl = make("parallel_jaw")
    lo, hi = ctrl.ik_model.jnt_range.T
    rng = np.random.default_rng(0)
    q_prev = ctrl.q_des
    for i in range(1000):
        kind = i % 3
        if kind == 0:
            pos = rng.uniform(-3, 3, 3)  # mostly far away
        elif kind == 1:
            pos = rng.uniform([0.2, -0.5, -0.5], [0.8, 0.5, 0.0])  # inside the table
        else:
            pos = rng.uniform([0.2, -0.4, 0.0], [0.8, 0.4, 0.6])
        ctrl.set_target(pos, random_rotation(rng))
        for _ in range(2):
            ik_only_step(model, data, ctrl)
            q = ctrl.q_des
            assert np.all(np.isfinite(q))
            assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
            assert np.all(np.abs(q - q_prev) <= PANDA_VELOCITY_LIMITS * CONTROL_PERIOD + 1e-9)
            q_prev = q


@pytest.mark.parametrize("hand", ["parallel_jaw", "shadow"])
def test_absurd_targets_with_physics_stay_in_limits(hand: str) -> None:
    model, data, ctrl = make(hand)
    jids = [model.joint(j).id for j in ARM_JOINTS]
    lo, hi = model.jnt_range[jids].T
    rng = np.random.default_rng(2)
    for target in ([3.0, 0.0, 0.5], [0.5, 0.0, -0.4], [-1.0, -1.0, 2.0], [0.0, 0.0, 0.0]):
        ctrl.set_target(np.array(target), random_rotation(rng))
        for _ in range(25):
            ctrl.step()
            mujoco.mj_step(model, data, nstep=20)
            q = arm_qpos(model, data)
            assert np.all(np.isfinite(data.qpos))
            assert np.all(q >= lo - 1e-3) and np.all(q <= hi + 1e-3), (target, q)
    # the hand stays off the table for a target inside it
    ctrl.set_target(np.array([0.5, 0.0, -0.3]), rotation_about((0, 0, 1), 0.0) @ np.diag([1.0, -1.0, -1.0]))
    for _ in range(40):
        ctrl.step()
        mujoco.mj_step(model, data, nstep=20)
    mujoco.mj_kinematics(model, data)
    assert data.site("palm").xpos[2] > MIN_PALM_HEIGHT[hand] - 0.005


def test_unreachable_target_settles_at_nearest_pose() -> None:
    model, data, ctrl = make("parallel_jaw")
    down = np.diag([1.0, -1.0, -1.0])
    ctrl.set_target(np.array([2.0, 0.0, 0.3]), down)  # 2 m away along +x
    for _ in range(80):
        ik_only_step(model, data, ctrl)
    q1 = ctrl.q_des
    for _ in range(10):
        ik_only_step(model, data, ctrl)
    assert np.abs(ctrl.q_des - q1).max() < 1e-3  # settled
    palm = data.site("palm").xpos
    assert palm[0] > 0.75  # stretched toward the target
    assert abs(palm[1]) < 0.02


def test_rate_limits() -> None:
    model, data, ctrl = make("parallel_jaw")
    p = ctrl.params
    pos0, rot0 = ctrl.tracked_pose
    ctrl.set_target(pos0 + np.array([0.25, 0.15, -0.25]), rotation_about((0, 0, 1), 1.5) @ rotation_about((1, 0, 0), 0.4) @ rot0)
    prev_p, prev_r = pos0, rot0
    for _ in range(30):
        ik_only_step(model, data, ctrl)
        tp, tr = ctrl.tracked_pose
        assert np.linalg.norm(tp - prev_p) <= p.max_translation + 1e-9
        assert geodesic_angle(tr, prev_r) <= p.max_rotation + 1e-6
        prev_p, prev_r = tp, tr
    target_p, target_r = ctrl.target_pose
    assert np.linalg.norm(prev_p - target_p) < 1e-9 and geodesic_angle(prev_r, target_r) < 1e-6


def test_target_clamped_above_table_and_validated() -> None:
    _, _, ctrl = make("parallel_jaw")
    ctrl.set_target([0.5, 0.0, -1.0], np.eye(3))
    assert ctrl.target_pose[0][2] == pytest.approx(MIN_PALM_HEIGHT["parallel_jaw"])
    with pytest.raises(ValueError):
        ctrl.set_target([np.nan, 0, 0], np.eye(3))
    with pytest.raises(ValueError):
        ctrl.set_target([0, 0], np.eye(3))
    ctrl.set_target([0.5, 0, 0.3], 2.0 * np.eye(3))  # not orthonormal: projected
    assert np.allclose(ctrl.target_pose[1], np.eye(3))


def test_fast_qp_equals_mink_solve_ik() -> None:
    model, data, fast = make("barrett")
    slow = PalmPoseController(model, data, "barrett", dataclasses.replace(fast.params, qp="mink"))
    rng = np.random.default_rng(3)
    for _ in range(20):
        pos, rot = rng.uniform([0.3, -0.3, 0.0], [0.7, 0.3, 0.4]), random_rotation(rng)
        for c in (fast, slow):
            c.configuration.update(rng.uniform(*c.ik_model.jnt_range.T) * 0.5)
            c.frame_task.set_target(c.configuration.get_transform_frame_to_world("palm", "site"))
        import mink

        T = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), pos)
        for c in (fast, slow):
            c.frame_task.set_target(T)
        q = fast.configuration.q
        slow.configuration.update(q)
        v_fast, v_slow = fast.solve(), slow.solve()
        assert v_fast is not None and v_slow is not None
        np.testing.assert_allclose(v_fast, v_slow, atol=1e-6)


@pytest.mark.parametrize("hand", HANDS)
def test_fast_qp_equals_mink_on_random_states(hand: str) -> None:
    """The "bounds" path (objective computed in place, limits as daqp bounds) equals
    mink.solve_ik to 1e-6 on random arm states (the table limit active in some of them), random
    targets, shifted wrist commands (Shadow) and custom tracking targets, for several dt."""
    import mink

    model, data, fast = make(hand)
    slow = PalmPoseController(model, data, hand, dataclasses.replace(fast.params, qp="mink"))
    rng = np.random.default_rng(11)
    lo, hi = fast.ik_model.jnt_range.T
    n_rows = n_cmp = 0
    for i in range(60):
        q = rng.uniform(lo, hi) if i % 2 else rng.uniform(lo, hi) * 0.5
        pos, rot = rng.uniform([0.2, -0.4, -0.05], [0.8, 0.4, 0.6]), random_rotation(rng)
        T = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), pos)
        dt = (CONTROL_PERIOD, CONTROL_PERIOD / 2, 0.01)[i % 3]
        for c in (fast, slow):
            c.configuration.update(q)
            c.frame_task.set_target(T)
        rows = fast._table_limit.compute_qp_inequalities(fast.configuration, dt)
        v_fast, v_slow = fast.solve(dt), slow.solve(dt)
        assert (v_fast is None) == (v_slow is None), (i, v_fast, v_slow)
        if v_fast is None:
            continue
        n_cmp += 1
        n_rows += not rows.inactive
        np.testing.assert_allclose(v_fast, v_slow, atol=1e-6, err_msg=f"state {i}")
    assert n_cmp >= 40 and n_rows >= 3, (n_cmp, n_rows)


def test_fast_step_equals_mink_step_with_physics() -> None:
    """Whole control periods: the fast controller and the mink one, fed the same simulation
    states, send the same joint targets (1e-6) — tracking, table limit, rate limits included."""
    model, data, fast = make("parallel_jaw")
    slow = PalmPoseController(model, data, "parallel_jaw", dataclasses.replace(fast.params, qp="mink"))
    rng = np.random.default_rng(5)
    for k in range(4):
        pos, rot = sample_palm_target(rng, fast)
        if k == 3:
            pos = np.array([0.5, 0.0, -0.2])  # inside the table: the table limit works
        for c in (fast, slow):
            c.set_target(pos, rot)
        for _ in range(15):
            saved = data.ctrl.copy()
            q_slow = slow.step()
            data.ctrl[:] = saved
            q_fast = fast.step()
            np.testing.assert_allclose(q_fast, q_slow, atol=1e-6)
            np.testing.assert_allclose(fast.q_des, slow.q_des, atol=1e-6)
            mujoco.mj_step(model, data, nstep=20)


def test_set_target_rotation_check() -> None:
    """set_target keeps a rotation, projects anything else (scaled, reflected, sheared)."""
    _, _, ctrl = make("parallel_jaw")
    rng = np.random.default_rng(4)
    for _ in range(20):
        r = random_rotation(rng)
        ctrl.set_target([0.5, 0.0, 0.3], r)
        np.testing.assert_allclose(ctrl.target_pose[1], r, atol=1e-9)
    r = random_rotation(rng)
    for bad in (r * 1.01, r @ np.diag([1.0, 1.0, -1.0]), r + 1e-4 * rng.normal(size=(3, 3))):
        ctrl.set_target([0.5, 0.0, 0.3], bad)
        got = ctrl.target_pose[1]
        assert np.allclose(got.T @ got, np.eye(3), atol=1e-9) and np.linalg.det(got) > 0
    with pytest.raises(ValueError):
        ctrl.set_target([0.5, 0.0, 0.3], np.full((3, 3), np.nan))
    with pytest.raises(ValueError):
        ctrl.set_target([0.5, 0.0, 0.3], np.eye(4))


def test_shadow_palm_chain_follows_wrist_command() -> None:
    """The IK model's palm matches the simulated palm once the wrist has settled at its target."""
    model, data, ctrl = make("shadow")
    wr = [model.actuator("hand/robot0:A_WRJ1").id, model.actuator("hand/robot0:A_WRJ0").id]
    data.ctrl[wr] = [-0.3, 0.2]
    for _ in range(40):
        ctrl.step()
        mujoco.mj_step(model, data, nstep=20)
    mujoco.mj_kinematics(model, data)
    ctrl.configuration.update(ctrl.q_des)
    ik_palm = ctrl.configuration.data.site("palm")
    assert np.linalg.norm(ik_palm.xpos - data.site("palm").xpos) < 2e-3
    assert geodesic_angle(ik_palm.xmat.reshape(3, 3), data.site("palm").xmat.reshape(3, 3)) < 0.01


def test_reset_places_arm() -> None:
    model, data, ctrl = make("parallel_jaw")
    q = np.array([0.2, -0.5, 0.1, -2.0, 0.1, 1.6, 0.5])
    out = ctrl.reset(q)
    np.testing.assert_allclose(out, q)
    np.testing.assert_allclose(arm_qpos(model, data), q)
    np.testing.assert_allclose(ctrl.q_des, q)
    pos, _ = ctrl.tracked_pose
    np.testing.assert_allclose(pos, data.site("palm").xpos, atol=1e-9)


def test_step_speed() -> None:
    """Median step() well under 1 ms even on a loaded machine (the bench measures ~100 us)."""
    model, data, ctrl = make("parallel_jaw")
    pos, rot = sample_palm_target(np.random.default_rng(0), ctrl)
    ctrl.set_target(pos, rot)
    ts = []
    for _ in range(100):
        t = time.perf_counter()
        ctrl.step()
        ts.append(time.perf_counter() - t)
    assert np.median(ts) < 1e-3


def _states_near_table(ctrl: PalmPoseController, rng: np.random.Generator, n: int, clear: bool):
    """Random arm states of the IK model with a hand geom near the table (within the detection
    distance); ``clear``: none penetrating it (every hand geom at least 1 mm above) and the rows
    in closed form; otherwise any state the closed form covers (penetrating ones included)."""
    lim = ctrl._table_limit
    lo, hi = ctrl.ik_model.jnt_range.T
    ft = np.zeros(6)
    found = 0
    for i in range(200_000):
        q = rng.uniform(lo, hi) if i % 2 else rng.uniform(lo, hi) * 0.5
        ctrl.configuration.update(q)
        d = ctrl.configuration.data
        if not lim.near(d, 0.0) or lim.closed_form_rows(d) <= 0:
            continue
        if clear and min(mujoco.mj_geomDistance(ctrl.ik_model, d, int(a), int(b), 1.0, ft)
                         for a, b in zip(lim._g1, lim._g2)) < 1e-3:
            continue
        found += 1
        yield q
        if found == n:
            return
    raise AssertionError(f"only {found} of {n} states found")


@pytest.mark.parametrize("hand", HANDS)
def test_table_limit_rows_equal_mink_collision_avoidance(hand: str) -> None:
    """TableCollisionLimit's rows are mink.CollisionAvoidanceLimit's (same pairs, same normal
    Jacobians) with the bound on the displacement (mink's bound times dt): in closed form
    (lowest points) on random arm states with the hand near the table but clear of it, and
    from mj_geomDistance (the fallback) on random states near the table."""
    import mink

    _, _, ctrl = make(hand)
    lim = ctrl._table_limit
    ref = mink.CollisionAvoidanceLimit(ctrl.ik_model, [(list(lim._hand), ["table"])], gain=lim.gain,
                                       minimum_distance_from_collisions=lim.minimum_distance_from_collisions,
                                       collision_detection_distance=lim.collision_detection_distance)
    rng = np.random.default_rng(2)
    dt = 0.04

    def compare(ours: mink.Constraint) -> int:
        theirs = ref.compute_qp_inequalities(ctrl.configuration, dt)
        active = np.isfinite(theirs.h)
        G_ref, h_ref = theirs.G[active], theirs.h[active] * dt
        if ours.inactive:
            assert not active.any()
            return 0
        assert ours.G.shape == G_ref.shape
        order, order_ref = np.lexsort(np.round(ours.G.T, 5)), np.lexsort(np.round(G_ref.T, 5))
        np.testing.assert_allclose(ours.G[order], G_ref[order_ref], atol=1e-6)
        np.testing.assert_allclose(ours.h[order], np.maximum(h_ref[order_ref], 0.0), atol=1e-9)
        return len(ours.h)

    n_rows = sum(compare(lim.compute_qp_inequalities(ctrl.configuration, dt))
                 for _ in _states_near_table(ctrl, rng, 12, clear=True))
    assert n_rows >= 12
    lo, hi = ctrl.ik_model.jnt_range.T
    n_measured = 0
    while n_measured < 10:
        ctrl.configuration.update(rng.uniform(lo, hi))
        if lim.near(ctrl.configuration.data, 0.0):
            n_measured += 1
            compare(lim.measured_rows(ctrl.configuration.data))


@pytest.mark.parametrize("hand", HANDS)
def test_table_rows_are_lowest_point_jacobians(hand: str) -> None:
    """Every closed-form row (penetrating states too, deeper than half the table's thickness
    among them: they are sent up) is minus the derivative of the height of a hand geom's
    lowest point (central finite differences of the IK model's kinematics, the
    lowest point found by brute force over dense surface samples), and its bound is
    ``gain max(height - clearance, 0)``."""
    _, _, ctrl = make(hand)
    lim, ik = ctrl._table_limit, ctrl.ik_model
    d = ctrl.configuration.data
    g = np.linspace(-1.0, 1.0, 41)
    u = np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3)
    u = u[np.abs(u).max(1) > 0.999]  # the cube's surface
    ang = np.linspace(0.0, 2 * np.pi, 1441)

    def heights(q: np.ndarray) -> np.ndarray:
        ctrl.configuration.update(q)
        out = np.empty(len(lim._hand))
        for k, geom in enumerate(lim._hand):
            R, c = d.geom_xmat[geom].reshape(3, 3), d.geom_xpos[geom]
            size, kind = ik.geom_size[geom], int(ik.geom_type[geom])
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                local = u * size
            elif kind == mujoco.mjtGeom.mjGEOM_MESH:
                a = lim._vert_adr[k]
                local = lim._mesh_vert[a:a + lim._vert_num[k]]
            else:  # capsule: end spheres; cylinder: rim circles
                z = np.array([-size[1], size[1]])
                ring = np.stack([np.cos(ang), np.sin(ang)], -1) * size[0]
                local = np.concatenate([np.c_[ring, np.full(len(ang), zz)] for zz in z])
                if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # lowest of the two end spheres
                    ends = c[2] + R[2, 2] * z
                    out[k] = ends.min() - size[0]
                    continue
            out[k] = (c[2] + local @ R[2]).min()
        return out

    rng = np.random.default_rng(4)
    n_rows = deep = 0
    eps = 1e-6
    for q in _states_near_table(ctrl, rng, 12, clear=False):
        n = lim.closed_form_rows(d)
        G, h = lim._G[:n].copy(), lim._h[:n].copy()
        z = heights(q) - lim.table_top
        rows = np.flatnonzero(z < lim.collision_detection_distance - 1e-7)
        assert len(rows) == n
        jac = np.empty((len(lim._hand), 7))
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = eps
            jac[:, j] = (heights(q + dq) - heights(q - dq)) / (2 * eps)
        ctrl.configuration.update(q)
        np.testing.assert_allclose(G, -jac[rows], atol=2e-4)
        np.testing.assert_allclose(h, lim.gain * np.maximum(z[rows] - lim.minimum_distance_from_collisions, 0.0),
                                   atol=2e-4 * lim.gain)
        n_rows += n
        deep += int(np.sum(z[rows] < -0.025))  # closer to the bottom face: mink would push it down
    assert n_rows >= 12 and deep >= 1, (n_rows, deep)


def test_shadow_fingers_posed_from_simulation_near_table() -> None:
    """Near the table, the IK model's finger geoms are where the simulated ones are (the
    fingers curled by their actuators); 0.1 mm: the wrist is posed at its commanded angles,
    which the simulated servo holds to within a few microradians."""
    from dextgen_ctrl.controller import build_ik_model

    model, data, ctrl = make("shadow")
    pos, rot = np.array([0.5, 0.0, 0.12]), ctrl.target_pose[1]
    fingers = [a for a in range(model.nu)
               if model.actuator(a).name.startswith("hand/") and "WRJ" not in model.actuator(a).name]
    data.ctrl[fingers] = model.actuator_ctrlrange[fingers, 1]
    ctrl.set_target(pos, rot)
    for _ in range(40):
        ctrl.step()
        mujoco.mj_step(model, data, nstep=20)
    mujoco.mj_kinematics(model, data)
    q = arm_qpos(model, data)
    ctrl._sync_hand()
    ctrl.configuration.update(q)
    open_hand = build_ik_model("shadow")  # the fingers as built (open)
    open_data = mujoco.MjData(open_hand)
    open_data.qpos[:] = q
    mujoco.mj_kinematics(open_hand, open_data)
    ik = ctrl.configuration.data
    curled = 0
    for g in ctrl._table_limit._hand:
        name = ctrl.ik_model.geom(g).name
        if not name:
            continue
        np.testing.assert_allclose(ik.geom_xpos[g], data.geom(name).xpos, atol=1e-4, err_msg=name)
        curled += np.linalg.norm(ik.geom_xpos[g] - open_data.geom_xpos[g]) > 0.005
    assert curled >= 5


def test_box_qp_equals_daqp_and_satisfies_kkt() -> None:
    """The compiled box-QP solver (used when only the joint and velocity limits apply) gives
    daqp's solution and satisfies the KKT conditions, from any starting guess: within the box,
    zero gradient on the free variables, multipliers of the right sign on the bounds."""
    import ctypes

    import daqp

    from dextgen_ctrl import ik_kernel

    rng = np.random.default_rng(0)
    n_active = 0
    for t in range(3000):
        A = rng.normal(size=(7, 7))
        H = A @ A.T * rng.uniform(0.01, 10) + np.eye(7) * 10 ** rng.uniform(-6, 0)
        c = rng.normal(size=7) * 10 ** rng.uniform(-3, 1)
        ub = rng.uniform(0, 0.1, 7)
        lb = -rng.uniform(0, 0.1, 7) if t % 3 else np.minimum(rng.uniform(-0.05, 0.05, 7), ub)
        # warm start: from zero, from the unconstrained minimiser (as the controller), from noise
        # and from a remembered active set (right, wrong or none)
        x = (np.zeros(7), -np.linalg.solve(H, c), rng.normal(size=7))[t % 3]
        iws = np.zeros(21, np.int64)
        if t % 4:
            iws[14:] = rng.integers(0, 4, 7)
        assert ik_kernel.box_qp(H, c, lb, ub, x, np.zeros(ik_kernel.WSL.SIZE), iws)
        x2 = x + rng.normal(size=7) * 0.01  # again, from the active set just found: the same answer
        assert ik_kernel.box_qp(H, c, lb, ub, x2, np.zeros(ik_kernel.WSL.SIZE), iws)
        np.testing.assert_allclose(x2, x, atol=1e-12)
        ref, _, flag, _ = daqp.solve(H, c, np.zeros((0, 7)), ub, lb, np.zeros(7, dtype=ctypes.c_int))
        assert flag > 0
        np.testing.assert_allclose(x, ref, atol=1e-6)
        assert np.all(x >= lb) and np.all(x <= ub)
        g = H @ x + c
        at_lo, at_hi = x <= lb, x >= ub
        free = ~(at_lo | at_hi)
        scale = np.abs(H).max() * 0.1 + np.abs(c).max()
        assert np.all(np.abs(g[free]) <= 1e-9 * scale)
        assert np.all(g[at_lo & ~at_hi] >= -1e-9 * scale) and np.all(g[at_hi & ~at_lo] <= 1e-9 * scale)
        n_active += int((~free).sum())
    assert n_active > 3000  # the bounds were active in many problems


def test_se3_log_jlog_equals_mink() -> None:
    """The compiled SE(3) log and its Jacobian (the frame task's error and rows) are mink's, for
    random transforms, tiny rotations and rotations near pi."""
    import mink

    from dextgen_ctrl import ik_kernel

    rng = np.random.default_rng(1)
    xi, jlog = np.zeros(6), np.zeros((6, 6))
    for i in range(300):
        rot = random_rotation(rng)
        if i % 3 == 1:  # tiny
            rot = rotation_about(rng.normal(size=3), 10 ** rng.uniform(-9, -3))
        elif i % 3 == 2:  # near pi
            rot = rotation_about(rng.normal(size=3), np.pi - 10 ** rng.uniform(-6, -1))
        T = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), rng.normal(size=3) * 0.3)
        ik_kernel.se3_log_jlog(T.wxyz_xyz[:4].copy(), T.wxyz_xyz[4:].copy(), xi, jlog)
        np.testing.assert_allclose(xi, T.log(), atol=1e-9, err_msg=str(i))
        np.testing.assert_allclose(jlog, T.jlog(), atol=1e-7, err_msg=str(i))


def test_period_arrays_are_packed_from_the_params_once_and_the_params_are_fixed() -> None:
    """The compiled period's constants come from the controller's params (one owner,
    :class:`dextgen_ctrl.period_arrays.PeriodArrays`); ``params`` cannot be swapped afterwards,
    and ``vmax dt`` follows the ``dt`` a solve asks for."""
    from dextgen_ctrl import ik_kernel as k
    from dextgen_ctrl.controller_params import PANDA_VELOCITY_LIMITS

    model, data, base = make("barrett")
    tuned = PalmPoseController(model, data, "barrett",
                               dataclasses.replace(base.params, posture_cost=0.05, max_translation=0.02,
                                                   limit_margin=0.05))
    for c in (base, tuned):
        S, V = c._arrays.S, c._arrays.V
        assert S[k.SL.MAX_TRANSLATION] == c.params.max_translation
        np.testing.assert_array_equal(V[k.VL.POSTURE_COST], c.posture_task.cost)
        np.testing.assert_allclose(V[k.VL.LO], c.ik_model.jnt_range[:, 0] + c.params.limit_margin)
    assert tuned._arrays.V[k.VL.POSTURE_COST][0] == pytest.approx(0.05) != base._arrays.V[k.VL.POSTURE_COST][0]
    with pytest.raises(AttributeError):
        tuned.params = base.params
    np.testing.assert_allclose(tuned._arrays.step_max, PANDA_VELOCITY_LIMITS * 0.04)
    tuned.set_target([0.5, 0.0, 0.3], np.diag([1.0, -1.0, -1.0]))
    assert tuned.solve(0.01) is not None
    np.testing.assert_allclose(tuned._arrays.step_max, PANDA_VELOCITY_LIMITS * 0.01)
    tuned.step()  # the period takes its own dt back
    np.testing.assert_allclose(tuned._arrays.step_max, PANDA_VELOCITY_LIMITS * 0.04)
