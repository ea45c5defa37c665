"""The DextGen Gymnasium envs: registration, check_env, layouts, rewards, seeding, faults."""

from __future__ import annotations

import math
import os
import warnings
from functools import lru_cache

import dextgen_ctrl  # noqa: F401  (first: registers the ids, picks MUJOCO_GL=egl before mujoco loads)
import gymnasium as gym
import mujoco
import numpy as np
import pytest

from dextgen_ctrl import rotations
from dextgen_ctrl.envs import ENV_IDS, register_envs
from dextgen_ctrl.envs import grasp_env as ge
from dextgen_ctrl.envs import layout as L


def _skip_without_egl() -> None:
    """Skip a rendering test only where this machine has no EGL library (and MuJoCo renders
    through EGL); any other failure of the renderer fails the test."""
    import ctypes.util

    if os.environ.get("MUJOCO_GL", "egl") == "egl" and ctypes.util.find_library("EGL") is None:
        pytest.skip("no libEGL on this machine (apt-get install libegl1 libegl-mesa0)")


@lru_cache(maxsize=None)
def _env(env_id: str, **kwargs) -> gym.Env:
    """One env per (id, kwargs) for the whole module (models and controllers are slow to build)."""
    return gym.make(env_id, disable_env_checker=True, **kwargs)


def _make(env_id: str, **kwargs) -> gym.Env:
    return _env(env_id, **kwargs)


# ----------------------------------------------------------------------------- registration


def test_every_id_registered_and_idempotent() -> None:
    hands, objects = ("ParallelJaw", "Barrett", "Shadow"), ("Cube", "Sphere", "Cylinder", "Mesh", "Reach")
    expected = {f"DextGen/{h}{o}{s}-v2" for h in hands for o in objects for s in ("", "Orient")}
    assert set(ENV_IDS) == expected and len(ENV_IDS) == 30
    register_envs()
    register_envs()
    for eid in expected:
        spec = gym.spec(eid)
        assert spec.max_episode_steps == 50
        assert spec.entry_point == "dextgen_ctrl.envs.grasp_env:GraspEnv"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = _make(env_id)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded observation boxes
        # its determinism check (reset with a seed, step, twice) must hold exactly
        warnings.filterwarnings("error", message=".*not equal.*")
        check_env(env.unwrapped, skip_render_check=True)


# ----------------------------------------------------------------------------- layouts


def _tiles(layout: dict[str, slice], n: int) -> bool:
    pos = 0
    for sl in sorted(layout.values(), key=lambda s: s.start):
        if sl.start != pos or sl.step not in (None, 1):
            return False
        pos = sl.stop
    return pos == n


@pytest.mark.parametrize("env_id,kwargs,expected", [
    ("DextGen/ParallelJawReach-v2", {}, {"translation": 3}),
    ("DextGen/ParallelJawReachOrient-v2", {}, {"translation": 3, "orientation": 6}),
    ("DextGen/ParallelJawReachOrient-v2", {"orientation_repr": "euler"}, {"translation": 3, "orientation": 3}),
    ("DextGen/ParallelJawCube-v2", {}, {"translation": 3, "orientation": 6, "hand": 1}),
    ("DextGen/ParallelJawCubeOrient-v2", {}, {"translation": 3, "orientation": 6, "hand": 1}),
    ("DextGen/ParallelJawCube-v2", {"orientation_control": False}, {"translation": 3, "hand": 1}),
    ("DextGen/ShadowSphere-v2", {}, {"translation": 3, "orientation": 6, "hand": 20}),
    ("DextGen/ShadowSphere-v2", {"orientation_control": False}, {"translation": 3, "hand": 20}),
    ("DextGen/BarrettCylinderOrient-v2", {"orientation_repr": "euler"},
     {"translation": 3, "orientation": 3, "hand": 4}),
])
def test_action_layout(env_id: str, kwargs: dict, expected: dict) -> None:
    env = _make(env_id, **kwargs)
    u = env.unwrapped
    assert {k: s.stop - s.start for k, s in u.action_layout.items()} == expected
    assert list(u.action_layout) == [k for k in ("translation", "orientation", "hand") if k in expected]
    assert _tiles(u.action_layout, env.action_space.shape[0])
    assert u.orientation_repr == kwargs.get("orientation_repr", "6d")
    assert env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawCubeOrient-v2", "DextGen/ShadowReachOrient-v2",
                                    "DextGen/BarrettMesh-v2"])
def test_observation_layout_and_values(env_id: str) -> None:
    env = _make(env_id)
    u = env.unwrapped
    obs, _ = env.reset(seed=3)
    for _ in range(3):
        obs, *_ = env.step(env.action_space.sample())
    ol = u.observation_layout
    n = env.observation_space["observation"].shape[0]
    assert _tiles(ol, n)
    o = obs["observation"]
    d, m = u.data, u.model
    n_hand_joints = sum(1 for j in range(m.njnt) if m.joint(j).name.startswith("hand/"))
    assert ol["hand_qpos"].stop - ol["hand_qpos"].start == n_hand_joints
    np.testing.assert_allclose(o[ol["palm_pos"]], d.site("palm").xpos)
    rp = d.site("palm").xmat.reshape(3, 3)
    np.testing.assert_allclose(rotations.matrix_from_rot6d(o[ol["palm_rot6d"]]), rp, atol=1e-9)
    hand_j = [j for j in range(m.njnt) if m.joint(j).name.startswith("hand/")]
    np.testing.assert_array_equal(o[ol["hand_qpos"]], d.qpos[m.jnt_qposadr[hand_j]])
    v = np.zeros(6)  # [angular, linear], world frame, at the site / body origin
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("palm").id, v, 0)
    assert np.abs(v).max() > 1e-3  # (the arm is moving)
    np.testing.assert_allclose(o[ol["palm_linvel"]], v[3:], atol=1e-12)
    np.testing.assert_allclose(o[ol["palm_angvel"]], v[:3], atol=1e-12)
    orient_names = ["palm_rot6d"]
    if u.reach:
        assert not any(k.startswith("object") for k in ol)
        np.testing.assert_allclose(obs["achieved_goal"][:3], o[ol["palm_pos"]])
    else:
        orient_names += ["object_rot6d", "object_rel_rot6d"]
        ro = d.body("object").xmat.reshape(3, 3)
        po = d.body("object").xpos
        np.testing.assert_allclose(o[ol["object_pos"]], po)
        np.testing.assert_allclose(o[ol["object_rel_pos"]], rp.T @ (po - d.site("palm").xpos), atol=1e-12)
        np.testing.assert_allclose(rotations.matrix_from_rot6d(o[ol["object_rel_rot6d"]]), rp.T @ ro, atol=1e-9)
        np.testing.assert_allclose(obs["achieved_goal"][:3], po)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, m.body("object").id, v, 0)
        np.testing.assert_allclose(o[ol["object_linvel"]], v[3:], atol=1e-12)
        np.testing.assert_allclose(o[ol["object_angvel"]], v[:3], atol=1e-12)
    want = np.concatenate([np.arange(ol[k].start, ol[k].stop) for k in orient_names])
    np.testing.assert_array_equal(np.sort(u.orientation_obs_indices), want)
    assert u.orientation_obs_indices.dtype.kind == "i"
    n_goal = 9 if u.orient else 3
    assert obs["desired_goal"].shape == obs["achieved_goal"].shape == (n_goal,)
    np.testing.assert_array_equal(u.goal_orientation_indices, np.arange(3, 9) if u.orient else [])
    if u.orient:
        np.testing.assert_allclose(rotations.matrix_from_rot6d(obs["achieved_goal"][3:]),
                                   rp if u.reach else ro, atol=1e-9)


# ----------------------------------------------------------------------------- rewards


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawReach-v2", "DextGen/ParallelJawReachOrient-v2",
                                    "DextGen/ParallelJawCubeOrient-v2"])
def test_compute_reward_batch_equals_step_rewards(env_id: str) -> None:
    env = _make(env_id)
    u = env.unwrapped
    u.angle_threshold = 0.6 if u.orient else math.pi
    from dextgen_ctrl.render import reach_policy

    greedy = reach_policy(env) if u.reach else None
    ags, dgs, rs, succ = [], [], [], []
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    for t in range(40):
        a = greedy(obs) if (greedy is not None and (t % 2 or t >= 16)) else rng.uniform(-1, 1, env.action_space.shape)
        obs, r, _, _, info = env.step(a.astype(np.float32))
        ags.append(obs["achieved_goal"])
        dgs.append(obs["desired_goal"])
        rs.append(r)
        succ.append(info["is_success"])
    ags, dgs, rs = np.array(ags), np.array(dgs), np.array(rs)
    batch = u.compute_reward(ags, dgs, None)
    np.testing.assert_array_equal(batch, rs)
    np.testing.assert_array_equal(np.array(succ), (rs == 0).astype(float))
    u.angle_threshold = math.pi
    # Any batch shape; HER-style relabelling against achieved goals of the same episode.
    rel = u.compute_reward(ags.reshape(5, 8, -1), ags[::-1].reshape(5, 8, -1), {})
    assert rel.shape == (5, 8)
    np.testing.assert_array_equal(rel.reshape(-1), u.compute_reward(ags, ags[::-1], {}))
    assert np.all(u.compute_reward(ags, ags, {}) == 0.0)
    if u.reach:
        assert 0.0 in rs and -1.0 in rs  # the greedy steps reach the goal


def test_success_labels_distance() -> None:
    env = _make("DextGen/ParallelJawCube-v2")
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    ag = obs["achieved_goal"]
    obs, info = env.reset(seed=0, options={"goal": ag + [0.0, 0.0, 0.03]})
    assert info["is_success"] == 1.0 and "angle_threshold" not in info
    obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert r == 0.0 and info["is_success"] == 1.0 and not term
    obs, info = env.reset(seed=0, options={"goal": ag + [0.0, 0.0, 0.06]})
    assert info["is_success"] == 0.0
    g = obs["achieved_goal"]
    assert u.compute_reward(g, g + [0.049, 0, 0], None) == 0.0
    assert u.compute_reward(g, g + [0.051, 0, 0], None) == -1.0


def test_angle_threshold_orient() -> None:
    assert ge.GraspEnv("parallel_jaw", "cube", True).angle_threshold == math.pi  # the default
    env = _make("DextGen/ParallelJawCubeOrient-v2")
    u = env.unwrapped
    u.angle_threshold = math.pi
    obs, _ = env.reset(seed=0)
    ag = obs["achieved_goal"]
    turned = rotations.rotation_about((0, 0, 1), 0.5) @ rotations.matrix_from_rot6d(ag[3:])
    goal = np.concatenate([ag[:3], rotations.rot6d_from_matrix(turned)])
    obs, info = env.reset(seed=0, options={"goal": goal})
    assert info["angle_threshold"] == pytest.approx(math.pi) and info["is_success"] == 1.0
    u.angle_threshold = 0.4
    obs, r, *_, info = env.step(np.concatenate([[0, 0, 0], u.home_rotation[:, 0], u.home_rotation[:, 1], [1]]
                                                ).astype(np.float32))
    assert info["angle_threshold"] == 0.4 and r == -1.0 and info["is_success"] == 0.0
    assert u.compute_reward(obs["achieved_goal"], obs["desired_goal"], None) == -1.0
    u.angle_threshold = 0.6
    assert u.compute_reward(obs["achieved_goal"], obs["desired_goal"], None) == 0.0
    u.angle_threshold = math.pi
    for bad in (0.0, -1.0, float("nan")):  # a clear error, the threshold kept
        with pytest.raises(ValueError, match="angle_threshold must be a positive angle"):
            u.angle_threshold = bad
        with pytest.raises(ValueError, match="distance_threshold must be a positive distance"):
            u.distance_threshold = bad
    assert u.angle_threshold == math.pi and u.distance_threshold == 0.05


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawReachOrient-v2", "DextGen/ShadowCubeOrient-v2"])
def test_orient_goals_distribution(env_id: str) -> None:
    env = _make(env_id)
    u = env.unwrapped
    base = u.home_rotation if u.reach else np.eye(3)
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        g = obs["desired_goal"]
        rel = rotations.matrix_from_rot6d(g[3:]) @ base.T  # the turn, in the world frame
        roll, pitch, yaw = rotations.matrix_to_euler(rel)
        assert abs(yaw) <= math.pi / 2 + 1e-9
        assert abs(roll) <= math.pi / 10 + 1e-9 and abs(pitch) <= math.pi / 10 + 1e-9
        box = L.REACH_GOAL if u.reach else np.vstack([L.OBJECT_AREA, [[0.0, 1.0]]])
        assert np.all(g[:2] >= box[:2, 0]) and np.all(g[:2] <= box[:2, 1])


def test_object_start_yaw_range() -> None:
    """The object's start yaw about its rest orientation: any yaw by default, within
    ``object_yaw_range`` when given (the authors' 0.05 rad), measured on the object's body."""
    def yaws(**kw):
        env = _make("DextGen/ParallelJawCubeOrient-v2", **kw)
        u, out = env.unwrapped, []
        for seed in range(40):
            env.reset(seed=seed)
            out.append(rotations.matrix_to_euler(u.data.xmat[u._obj_body].reshape(3, 3))[2])
        return np.abs(np.array(out))

    wide, narrow = yaws(), yaws(object_yaw_range=0.05)
    assert wide.max() > 1.5 and np.all(narrow <= 0.05 + 1e-6) and narrow.max() > 0.02
    for bad in (-0.1, 4.0, "wide"):
        with pytest.raises(ValueError, match="object_yaw_range"):
            _make("DextGen/ParallelJawCubeOrient-v2", object_yaw_range=bad)
    with pytest.raises(ValueError, match="object_yaw_range"):
        _make("DextGen/ParallelJawReach-v2", object_yaw_range=0.05)


def test_start_grasped_starts_with_the_object_held() -> None:
    """``start_grasped=1``: every episode starts with the sphere lifted in the BarrettHand by
    the scripted grasp, the goal and the object's start as without it (same seed), and the
    grip holds: ten steps of the closed hand and no motion leave the sphere up. ``0.5``: about
    half of the episodes. Out-of-range values and tasks the script cannot act on are refused."""
    plain, grasped = _make("DextGen/BarrettSphere-v2"), _make("DextGen/BarrettSphere-v2", start_grasped=1.0)
    u = grasped.unwrapped
    ol = u.observation_layout
    rest = u._obj_rest_z
    for seed in range(4):
        o0, _ = plain.reset(seed=seed)
        o1, info = grasped.reset(seed=seed)
        np.testing.assert_array_equal(o0["desired_goal"], o1["desired_goal"])
        start, held = o0["observation"][ol["object_pos"]], o1["observation"][ol["object_pos"]]
        assert held[2] > rest + 0.05, (seed, held[2] - rest)
        assert np.linalg.norm(held[:2] - start[:2]) < 0.03  # lifted where it lay
        assert np.linalg.norm(o1["observation"][ol["palm_pos"]] - held) < 0.08
        assert info["is_success"] == float(u.compute_reward(o1["achieved_goal"], o1["desired_goal"], {}) == 0.0)
        a = np.zeros(grasped.action_space.shape, np.float32)
        a[u.action_layout["orientation"]] = np.concatenate([u.home_rotation[:, 0], u.home_rotation[:, 1]])
        a[u.action_layout["hand"]] = u._start_script.params.closed
        for _ in range(10):
            obs, *_ = grasped.step(a)
        assert obs["observation"][ol["object_pos"]][2] > rest + 0.05, seed
    half = _make("DextGen/BarrettSphere-v2", start_grasped=0.5)
    lifted = [half.reset(seed=s)[0]["observation"][ol["object_pos"]][2] > rest + 0.03 for s in range(24)]
    assert 0.2 < np.mean(lifted) < 0.8, np.mean(lifted)
    for bad in (-0.1, 1.5, "half"):
        with pytest.raises(ValueError, match="start_grasped"):
            ge.GraspEnv("barrett", "sphere", start_grasped=bad)
    with pytest.raises(ValueError, match="start_grasped: a Reach task"):
        ge.GraspEnv("parallel_jaw", None, start_grasped=0.5)
    with pytest.raises(ValueError, match="start_grasped: no scripted eigengrasp grasp for the barrett hand and the sphere"):
        ge.GraspEnv("barrett", "sphere", n_eigengrasps=2, start_grasped=0.5)


def test_start_grasped_runs_the_given_start_policy() -> None:
    """``start_policy``: the env builds its grasped starts from the callable it is given (here a
    policy that only raises the open hand, "carrying" from its third step), not from the
    scripted grasp; a factory's ``ValueError`` is the env's, named ``start_grasped``; a value that
    is not callable is refused."""

    class RaiseHand:
        def __init__(self, env):
            self.env, self.phase, self.calls = env.unwrapped if hasattr(env, "unwrapped") else env, "approach", 0

        def reset(self):
            self.phase, self.calls = "approach", 0

        def __call__(self, obs):
            u = self.env
            self.calls += 1
            self.phase = "carry" if self.calls >= 3 else "approach"
            a = np.zeros(u.action_space.shape, np.float32)
            a[u.action_layout["translation"]] = (0.0, 0.0, 1.0)
            a[u.action_layout["orientation"]] = np.concatenate([u.home_rotation[:, 0], u.home_rotation[:, 1]])
            return a

    plain = ge.GraspEnv("barrett", "sphere")
    raised = ge.GraspEnv("barrett", "sphere", start_grasped=1.0, start_policy=RaiseHand)
    ol = plain.observation_layout
    o0, _ = plain.reset(seed=0)
    o1, _ = raised.reset(seed=0)
    assert isinstance(raised._start_script, RaiseHand) and raised._start_script.calls == 3
    lift = o1["observation"][ol["palm_pos"]][2] - o0["observation"][ol["palm_pos"]][2]
    assert lift > 0.01, lift  # three steps up before the episode began
    np.testing.assert_allclose(o1["observation"][ol["object_pos"]], o0["observation"][ol["object_pos"]], atol=2e-3)

    def refuses(env):
        raise ValueError("no grasp for this hand")

    with pytest.raises(ValueError, match="start_grasped: no grasp for this hand"):
        ge.GraspEnv("barrett", "sphere", start_grasped=0.5, start_policy=refuses)
    with pytest.raises(ValueError, match="start_policy: expected a callable"):
        ge.GraspEnv("barrett", "sphere", start_grasped=0.5, start_policy="scripted")


def test_start_grasped_on_the_eigengrasp_shadowhand() -> None:
    """A hand that acts through eigengrasps starts grasped by its scripted grasp in eigengrasp
    weights (``dextgen_ctrl.eigen_grasp``): the sphere starts risen above where it lay, under the
    palm, with the goal of the plain start (same seed), and on goals in the air it is still held
    3 cm up after 10 more steps of that script (closed weights commanded). A count of
    eigengrasps that grasp's weights are not of is refused at construction."""
    from dextgen_ctrl.eigen_grasp import EIGEN_GRASPS

    plain = _make("DextGen/ShadowSphere-v2", n_eigengrasps=7)
    grasped = _make("DextGen/ShadowSphere-v2", n_eigengrasps=7, start_grasped=1.0)
    u = grasped.unwrapped
    ol, rest = u.observation_layout, u._obj_rest_z
    risen, held = [], []
    for seed in (0, 1, 2, 3, 4, 7, 8):  # 3, 4, 7, 8: goals more than 5 cm above the table
        o0, _ = plain.reset(seed=seed)
        o1, _ = grasped.reset(seed=seed)
        np.testing.assert_array_equal(o0["desired_goal"], o1["desired_goal"])
        held_at = o1["observation"][ol["object_pos"]]
        assert np.linalg.norm(held_at[:2] - o0["observation"][ol["object_pos"]][:2]) < 0.03, seed
        assert np.linalg.norm(o1["observation"][ol["palm_pos"]] - held_at) < 0.12, seed
        risen.append(held_at[2] - rest)
        if o1["desired_goal"][2] > rest + 0.05:
            script, obs = u._start_script, o1
            assert np.allclose(script.params.closed, EIGEN_GRASPS[("shadow", "sphere")].closed)
            for _ in range(10):
                obs, *_ = grasped.step(script(obs))
            held.append(obs["observation"][ol["object_pos"]][2] - rest)
    assert np.mean(np.array(risen) > 0.03) >= 0.7, risen
    assert len(held) == 4 and np.sum(np.array(held) > 0.03) >= 3, held
    with pytest.raises(ValueError, match="start_grasped: .*n_eigengrasps"):
        ge.GraspEnv("shadow", "sphere", n_eigengrasps=5, start_grasped=0.5)


def test_object_goal_heights() -> None:
    env = _make("DextGen/ParallelJawSphere-v2")
    rest = env.unwrapped._obj_rest_z
    zs = np.array([env.reset(seed=s)[0]["desired_goal"][2] for s in range(40)])
    on_table = np.isclose(zs, rest)
    assert 5 < on_table.sum() < 35
    assert np.all(zs >= rest - 1e-12) and np.all(zs <= rest + L.GOAL_HEIGHT_MAX + 1e-12)
    obs, _ = env.reset(seed=0)
    o = obs["observation"]
    ol = env.unwrapped.observation_layout
    assert o[ol["object_pos"]][2] == pytest.approx(rest, abs=2e-3)
    np.testing.assert_allclose(rotations.matrix_from_rot6d(o[ol["palm_rot6d"]]), env.unwrapped.home_rotation,
                               atol=1e-3)


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawCube-v2", "DextGen/BarrettSphere-v2", "DextGen/ShadowSphere-v2"])
def test_start_and_goal_regions(env_id: str) -> None:
    """The authors' regions: palm around the table centre at the hand's height, object and goal
    in their boxes, at least 0.10 m apart (xy)."""
    env = _make(env_id)
    u = env.unwrapped
    ol = u.observation_layout
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        o, g = obs["observation"], obs["desired_goal"]
        palm, obj = o[ol["palm_pos"]], o[ol["object_pos"]]
        assert np.all(np.abs(palm[:2] - L.TABLE_CENTER) <= L.PALM_START_RANGE + 1e-3)
        assert palm[2] == pytest.approx(L.PALM_START_HEIGHT[u.hand], abs=1e-3)
        assert np.all(np.abs(obj[:2] - L.TABLE_CENTER) <= L.OBJECT_RANGE + 2e-3)
        assert np.all(np.abs(g[:2] - L.TABLE_CENTER) <= L.GOAL_RANGE + 1e-9)
        assert np.hypot(*(obj[:2] - palm[:2])) >= L.MIN_OBJECT_PALM_DISTANCE - 2e-3
        assert np.hypot(*(g[:2] - obj[:2])) >= L.MIN_GOAL_OBJECT_DISTANCE - 2e-3


def test_reach_start_box() -> None:
    env = _make("DextGen/ParallelJawReach-v2")
    for seed in range(10):
        palm = env.reset(seed=seed)[0]["observation"][:3]
        assert np.all(palm >= L.PALM_START[:, 0] - 1e-3) and np.all(palm <= L.PALM_START[:, 1] + 1e-3)


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawCube-v2", "DextGen/ParallelJawReach-v2"])
def test_command_is_anchored_to_the_measured_palm(env_id: str) -> None:
    """Markov: after any history, a step commands the measured palm plus 0.05 m * a (no target
    that ran ahead of the hand), and the palm then moves toward that command."""
    env = _make(env_id)
    u = env.unwrapped
    ol, tr = u.observation_layout, u.action_layout["translation"]
    rng = np.random.default_rng(3)
    obs, _ = env.reset(seed=2)
    for t in range(60):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        if "orientation" in u.action_layout:  # keep the palm roughly down, so the moves are reachable
            a[u.action_layout["orientation"]] = np.concatenate([u.home_rotation[:, 0], u.home_rotation[:, 1]])
        palm = obs["observation"][ol["palm_pos"]].copy()
        obs, *_ = env.step(a)
        step = 0.05 * a[tr].astype(np.float64)
        want = np.clip(palm + step, u.workspace[:, 0], u.workspace[:, 1])
        np.testing.assert_allclose(u.palm_target, want, atol=1e-12)
    # From rest, a step moves the palm toward its command (under random actions the arm's
    # momentum may carry it past: that is physics, and the observed palm velocity tells it).
    hold = np.zeros(env.action_space.shape, np.float32)
    if "orientation" in u.action_layout:
        hold[u.action_layout["orientation"]] = np.concatenate([u.home_rotation[:, 0], u.home_rotation[:, 1]])
    for trial in range(8):
        env.reset(seed=10 + trial)
        for _ in range(8):
            obs, *_ = env.step(hold)
        palm = obs["observation"][ol["palm_pos"]].copy()
        a = hold.copy()
        a[tr] = rng.uniform(-1, 1, 3)
        obs, *_ = env.step(a)
        want = u.palm_target
        new = obs["observation"][ol["palm_pos"]]
        assert np.linalg.norm(new - want) < 0.85 * np.linalg.norm(palm - want)


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawCube-v2", "DextGen/BarrettSphere-v2", "DextGen/ShadowSphere-v2"])
def test_palm_stops_when_the_command_stops(env_id: str) -> None:
    """No hidden joint targets: after one full-speed step and then zero translation, the palm
    stops within two steps (the joint targets restart at the measured arm every step; kept, a
    moving arm ran on toward them for 1.5 cm over the next six steps)."""
    env = _make(env_id)
    u = env.unwrapped
    ol, tr = u.observation_layout, u.action_layout["translation"]
    hold = np.zeros(env.action_space.shape, np.float32)
    if "orientation" in u.action_layout:
        hold[u.action_layout["orientation"]] = np.concatenate([u.home_rotation[:, 0], u.home_rotation[:, 1]])
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(3):
            env.step(hold)
        a = hold.copy()
        a[tr] = (1.0, 0.0, 0.0)
        env.step(a)
        xs = [env.step(hold)[0]["observation"][ol["palm_pos"]][0] for _ in range(7)]
        assert abs(xs[-1] - xs[1]) < 2e-3, (seed, np.round(xs, 4))


# ----------------------------------------------------------------------------- hand / eigengrasps


@pytest.mark.parametrize("env_id,kwargs,n_hand", [
    ("DextGen/ShadowCube-v2", {"n_eigengrasps": 5}, 5),
    ("DextGen/ShadowMeshOrient-v2", {"n_eigengrasps": 3}, 3),
    ("DextGen/BarrettSphere-v2", {"eigengrasps": str(ge.default_eigengrasp_file("barrett")), "n_eigengrasps": 2}, 2),
    ("DextGen/BarrettSphere-v2", {"eigengrasps": str(ge.default_eigengrasp_file("barrett"))}, 4),
])
def test_eigengrasp_action_size_and_map(env_id: str, kwargs: dict, n_hand: int) -> None:
    from dextgen_ctrl.hand_maps import HandCommandMap, load_eigengrasps

    env = _make(env_id, **kwargs)
    u = env.unwrapped
    hs = u.action_layout["hand"]
    assert hs.stop - hs.start == n_hand == u.n_eigengrasps
    assert hs.stop == env.action_space.shape[0]
    path = kwargs.get("eigengrasps") or ge.default_eigengrasp_file(u.hand)
    eg = load_eigengrasps(path, u.hand, u.hand_actuators, n_hand)
    cmd = HandCommandMap(u.model)
    w = np.random.default_rng(0).uniform(-1, 1, n_hand)
    env.reset(seed=0)
    a64 = np.zeros(env.action_space.shape)
    a64[hs] = w
    env.step(a64)  # (a float64 action: the hand command is written before the physics and held)
    np.testing.assert_allclose(u.data.ctrl[cmd.actuator_ids], cmd.to_ctrl(eg.command(w)), atol=1e-12)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    a[hs] = w
    env.step(a)
    np.testing.assert_allclose(u.data.ctrl[cmd.actuator_ids], cmd.to_ctrl(eg.command(a[hs].astype(float))),
                               atol=1e-12)


def test_per_actuator_hand_map() -> None:
    from dextgen_ctrl.hand_maps import HandCommandMap

    for env_id in ("DextGen/ParallelJawCube-v2", "DextGen/ShadowSphere-v2"):
        u = _make(env_id).unwrapped
        cmd = HandCommandMap(u.model)
        assert u.n_eigengrasps is None and u.action_layout["hand"].stop - u.action_layout["hand"].start == cmd.n
        w = np.random.default_rng(1).uniform(-1, 1, cmd.n)
        u.reset(seed=0)
        a = np.zeros(u.action_space.shape)
        a[u.action_layout["hand"]] = w
        u.step(a)  # the command the step wrote (held through the physics)
        np.testing.assert_allclose(u.data.ctrl[cmd.actuator_ids], cmd.to_ctrl(w), atol=1e-15)


def test_bad_eigengrasp_arguments(tmp_path) -> None:
    from dextgen_ctrl.hand_maps import EigengraspFileError

    with pytest.raises(EigengraspFileError, match="n_eigengrasps"):
        ge.GraspEnv("parallel_jaw", "cube", n_eigengrasps=3)
    with pytest.raises(EigengraspFileError, match="no such eigengrasp file"):
        ge.GraspEnv("parallel_jaw", "cube", eigengrasps=tmp_path / "missing.json")
    with pytest.raises(EigengraspFileError, match="'hand'"):
        ge.GraspEnv("parallel_jaw", "cube", eigengrasps=ge.default_eigengrasp_file("shadow"))
    with pytest.raises(ValueError, match="orientation_repr"):
        ge.GraspEnv("parallel_jaw", "cube", orientation_repr="quaternion")


# ----------------------------------------------------------------------------- seeding


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawCubeOrient-v2", "DextGen/ShadowReach-v2",
                                    "DextGen/ShadowCubeOrient-v2"])
def test_seeding_same_actions_same_observations(env_id: str) -> None:
    """The same seed and actions give bit-identical observations, whatever ran before in the
    same env (no state of an earlier episode, e.g. the controller's QP warm start, leaks in)."""
    env = _make(env_id)
    actions = np.random.default_rng(5).uniform(-1, 1, (25,) + env.action_space.shape).astype(np.float32)

    def rollout(seed: int) -> np.ndarray:
        obs, _ = env.reset(seed=seed)
        out = [np.concatenate([obs["observation"], obs["desired_goal"]])]
        for a in actions:
            obs, *_ = env.step(a)
            out.append(np.concatenate([obs["observation"], obs["desired_goal"]]))
        return np.array(out)

    a = rollout(7)
    other = rollout(8)
    np.testing.assert_array_equal(rollout(7), a)
    assert not np.array_equal(other[0], a[0])


# ----------------------------------------------------------------------------- faults


def test_bad_actions() -> None:
    env = _make("DextGen/ParallelJawCubeOrient-v2")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    bad = a.copy()
    bad[4] = np.nan
    with pytest.raises(ValueError, match=r"action\[4\] \(orientation\[1\]\)"):
        env.step(bad)
    bad = a.copy()
    bad[9] = np.inf
    with pytest.raises(ValueError, match=r"action\[9\] \(hand\[0\]\) is inf"):
        env.step(bad)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))
    # Degenerate 6D (zero and parallel columns) and out-of-range values: valid rotations.
    for rot in (np.zeros(6), np.array([1.0, 0, 0, 2.0, 0, 0]), np.array([0, 0, 0, 0, 1.0, 0])):
        obs, r, term, trunc, info = env.step(np.concatenate([[5.0, -5.0, 0.0], rot, [3.0]]).astype(np.float32))
        assert np.all(np.isfinite(obs["observation"])) and "physics_error" not in info
        R = env.unwrapped._target_rot
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    t = env.unwrapped._target_pos
    ws = env.unwrapped.workspace
    assert np.all(t >= ws[:, 0]) and np.all(t <= ws[:, 1])


def test_step_kernel_action_matches_reference() -> None:
    """The compiled action arithmetic equals the reference: rotations.matrix_from_rot6d /
    euler_to_matrix (and their quaternion), the clipped translation, the hand projection;
    degenerate 6D and non-finite actions are reported, not written."""
    from dextgen_ctrl.envs import step_kernel as K
    from dextgen_ctrl.hand_maps import ActuatorMap

    rng = np.random.default_rng(0)
    ws_lo, ws_hi = np.array([0.2, -0.4, 0.02]), np.array([0.8, 0.4, 0.5])
    k, n = 3, 5
    mean, basis = rng.uniform(-0.5, 0.5, n), rng.normal(size=(k, n))
    low = rng.uniform(-1, 0, n)
    hand = ActuatorMap(low, low + 2 * rng.uniform(0.1, 1, n), mean, basis)
    half = hand.half
    act = np.array([4, 0, 6, 2, 1], dtype=np.int64)
    cases = list(rng.uniform(-1.3, 1.3, size=(200, 3 + 6 + k)))
    cases += [np.r_[0, 0, 0, 1.0, 2, 3, 2, 4, 6, 0, 0, 0], np.r_[0, 0, 0, 1e-12, 0, 0, 0, 1, 0, 0, 0, 0]]
    for i, a in enumerate(cases):
        for dtype in (np.float32, np.float64):
            a = a.astype(dtype)
            x = np.clip(a.astype(np.float64), -1, 1)
            pos, rot, quat, ctrl = np.array([0.5, 0.0, 0.3]), np.eye(3), np.zeros(4), np.zeros(7)
            status = K.apply_action(a, *K.action_params(0.05, ws_lo, ws_hi, 3, 6, 9, hand, act),
                                    pos, rot, quat, ctrl)
            np.testing.assert_allclose(pos, np.clip([0.5, 0.0, 0.3] + 0.05 * x[:3], ws_lo, ws_hi), atol=1e-15)
            ref = rotations.gram_schmidt(x[3:6], x[6:9])  # (tolerant: the degenerate cases too)
            if status == K.ACTION_OK:
                np.testing.assert_allclose(rot, ref, atol=1e-12)
                want = np.zeros(4)
                mujoco.mju_mat2Quat(want, ref.reshape(9))
                np.testing.assert_allclose(quat, want, atol=1e-12)
            else:  # only the degenerate cases (the env applies rotations.gram_schmidt's fallback)
                assert status == K.ACTION_DEGENERATE_6D and i >= 200
            c = np.clip(mean + x[9:] @ basis, -1, 1)
            np.testing.assert_allclose(ctrl[act], low + (c + 1) * half, atol=1e-12)
            np.testing.assert_allclose(ctrl[act], hand.to_ctrl(x[9:]), atol=1e-12)  # the one map
    for e in rng.uniform(-1, 1, size=(50, 3)):
        rot, quat = np.eye(3), np.zeros(4)
        a = np.r_[0, 0, 0, e]
        params = K.action_params(0.05, ws_lo - 1, ws_hi, 3, 3, -1, None, act[:0])
        assert K.apply_action(a, *params, np.zeros(3), rot, quat, np.zeros(7)) == K.ACTION_OK
        np.testing.assert_allclose(rot, rotations.euler_to_matrix(np.pi * e), atol=1e-12)
    pos, ctrl = np.array([0.5, 0.0, 0.3]), np.zeros(7)
    bad = np.r_[0.1, 0, 0, 1, 0, 0, 0, 1, 0, np.nan, 0, 0]
    params = K.action_params(0.05, ws_lo, ws_hi, 3, 6, 9, hand, act)
    assert K.apply_action(bad, *params, pos, np.eye(3), np.zeros(4), ctrl) == K.ACTION_NOT_FINITE
    np.testing.assert_array_equal(pos, [0.5, 0.0, 0.3])
    assert not ctrl.any()


def test_physics_blow_up_truncates() -> None:
    env = _make("DextGen/ParallelJawCube-v2")
    u = env.unwrapped
    obs0, _ = env.reset(seed=0)
    obs1, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
    u.data.qvel[:] = 1e12  # MuJoCo: "Nan, Inf or huge value in QVEL" -> auto-reset, warning
    obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert trunc and not term and "physics_error" in info and "QVEL" in info["physics_error"]
    assert np.all(np.isfinite(obs["observation"]))
    np.testing.assert_array_equal(obs["observation"], obs1["observation"])  # the last finite one
    obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert trunc and "physics_error" in info
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs["observation"], obs0["observation"])
    obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert not trunc and "physics_error" not in info


def test_controller_failure_truncates(monkeypatch) -> None:
    env = _make("DextGen/ParallelJawReach-v2")
    env.reset(seed=0)

    def boom():
        raise RuntimeError("QP infeasible")

    monkeypatch.setattr(env.unwrapped.controller, "step", boom)
    obs, r, term, trunc, info = env.step(np.zeros(3, np.float32))
    assert trunc and "QP infeasible" in info["physics_error"] and np.all(np.isfinite(obs["observation"]))
    monkeypatch.undo()
    env.reset(seed=0)


# ----------------------------------------------------------------------------- rendering, bench


def test_render_rgb_array() -> None:
    env = gym.make("DextGen/ParallelJawReach-v2", render_mode="rgb_array", width=64, height=48,
                   disable_env_checker=True)
    try:
        env.reset(seed=0)
        _skip_without_egl()
        frame = env.render()
        assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    finally:
        env.close()
    assert _make("DextGen/ParallelJawReach-v2").unwrapped.render() is None


def test_bench_env_fields(monkeypatch) -> None:
    import time

    from benchmarks.env import bench_env

    calls = [0]
    real_step = ge.GraspEnv.step

    def step_with_a_stall(self, action):  # the 10th step: a 50 ms pause (as the VM's)
        calls[0] += 1
        if calls[0] == 10:
            time.sleep(0.05)
        return real_step(self, action)

    monkeypatch.setattr(ge.GraspEnv, "step", step_with_a_stall)
    out = bench_env("DextGen/ParallelJawReach-v2", steps=60, seed=0)
    for k in ("steps_per_s", "env_step_us", "physics_us", "overhead_ratio", "controller_us", "reset_us",
              "env_physics_us", "overhead_ratio_raw"):
        assert np.isfinite(out[k]) and out[k] > 0, k
    assert out["overhead_ratio"] == pytest.approx(out["env_step_us"] / out["physics_us"])
    assert out["overhead_ratio_raw"] == pytest.approx(out["env_step_us_raw"] / out["physics_us_raw"])
    assert out["replay_mismatches"] == 0  # the replay ends where the env step did
    assert 1 <= out["stalled_steps"] < 60  # the pause is left out of the means, kept in the raw ones
    assert out["env_step_us_raw"] - out["env_step_us"] > 0.5 * 50_000 / 60
    # the env step contains the controller and its own physics
    assert out["env_step_us"] > out["controller_us"] + 0.9 * out["env_physics_us"]
    assert out["physics_errors"] == 0


def test_render_episodes_writes_mp4(tmp_path) -> None:
    from dextgen_ctrl.render import render_episodes

    calls = []

    def policy(obs):
        calls.append(obs["observation"].shape)
        return np.zeros(3, np.float32)

    _skip_without_egl()
    out = render_episodes("DextGen/ParallelJawReach-v2", tmp_path / "v.mp4", policy=policy, episodes=2,
                          env_kwargs={"width": 64, "height": 48}, max_steps=2)
    assert out.is_file() and out.stat().st_size > 0 and len(calls) == 4
    with pytest.raises(ValueError, match="exactly one"):
        render_episodes("DextGen/ParallelJawReach-v2", tmp_path / "w.mp4")


def test_scripted_pick_policy_succeeds() -> None:
    from dextgen_ctrl.render import EnvPickPolicy, _scripted_policy

    env = _make("DextGen/ParallelJawCube-v2")
    policy = _scripted_policy(env)
    assert isinstance(policy, EnvPickPolicy)
    obs, _ = env.reset(seed=0)
    policy.reset()
    for _ in range(50):
        obs, r, term, trunc, info = env.step(policy(obs))
    assert info["is_success"] == 1.0 and r == 0.0
    assert not isinstance(_scripted_policy(_make("DextGen/ParallelJawReach-v2")), EnvPickPolicy)
