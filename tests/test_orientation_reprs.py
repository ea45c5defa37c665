"""The four orientation representations of the action (``orientation_repr``): the maps, the
compiled step, the palm in physics, the actor's head, and the errors for a bad name."""

from __future__ import annotations

from functools import lru_cache

import dextgen_ctrl  # noqa: F401  (first: registers the ids)
import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch

from dextgen_ctrl import rotations
from dextgen_ctrl.envs import layout as L
from dextgen_ctrl.envs import step_kernel as K
from dextgen_ctrl.envs.grasp_env import GraspEnv
from dextgen_ctrl.envs.orientation import action_to_matrix, matrix_to_action
from dextgen_ctrl.scripted_env import reach_policy
from policies.host_actor import HostActor
from policies.networks import ORIENTATION_HEADS, Actor, parse_action_layout
from policies.normalizer import Normalizer

REPRS = ("6d", "euler", "quat", "axisangle")
SIZES = {"6d": 6, "euler": 3, "quat": 4, "axisangle": 3}


@lru_cache(maxsize=None)
def _reach_orient(orientation_repr: str) -> GraspEnv:
    """One ParallelJawReachOrient env per representation (unwrapped: no 50-step limit)."""
    return GraspEnv("parallel_jaw", None, True, orientation_repr=orientation_repr)


def _test_rotations(n: int = 300) -> list[np.ndarray]:
    """Random rotations and the awkward ones: the identity, half turns about the axes and a
    diagonal, and the palm's home orientation (facing down)."""
    rng = np.random.default_rng(0)
    out = list(rotations.random_rotation(rng, n))
    out += [np.eye(3)] + [rotations.rotation_about(ax, np.pi) for ax in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1))]
    out += [rotations.rotation_about((0, 0, 1), 1e-9), _reach_orient("6d").home_rotation]
    return out


def test_the_envs_and_the_actor_agree_on_the_representations() -> None:
    assert L.ORIENTATION_REPRS == REPRS
    assert L.ORIENTATION_SIZES == SIZES
    assert {r: n for r, (_, n) in ORIENTATION_HEADS.items()} == SIZES
    assert set(K.ROT_KINDS) == set(REPRS) and 0 not in K.ROT_KINDS.values()
    for r in REPRS:
        assert L.action_layout(True, r, 2) == {"translation": slice(0, 3), "orientation": slice(3, 3 + SIZES[r]),
                                               "hand": slice(3 + SIZES[r], 5 + SIZES[r])}
        assert L.action_layout(False, r, 0) == {"translation": slice(0, 3)}


@pytest.mark.parametrize("orientation_repr", REPRS)
def test_rotation_to_action_to_rotation(orientation_repr: str) -> None:
    """Every rotation has an action in [-1, 1] that commands it exactly; quat gives the unit
    quaternion with w >= 0, axisangle a vector of length <= 1 (angle <= pi)."""
    for rot in _test_rotations():
        a = matrix_to_action(orientation_repr, rot)
        assert a.shape == (SIZES[orientation_repr],)
        assert np.all(np.abs(a) <= 1.0 + 1e-12)
        if orientation_repr == "quat":
            assert np.linalg.norm(a) == pytest.approx(1.0) and a[0] >= 0.0
        if orientation_repr == "axisangle":
            assert np.linalg.norm(a) <= 1.0 + 1e-12
        np.testing.assert_allclose(action_to_matrix(orientation_repr, a), rot, atol=1e-9)


@pytest.mark.parametrize("orientation_repr", ["quat", "axisangle"])
def test_canonical_actions_round_trip(orientation_repr: str) -> None:
    """Action -> rotation -> action is the identity on the canonical actions (unit quaternions
    with w > 0; rotation vectors shorter than 1), and a quaternion's scale and sign do not matter."""
    rng = np.random.default_rng(1)
    for _ in range(300):
        if orientation_repr == "quat":
            a = rng.normal(size=4)
            a *= np.sign(a[0]) / np.linalg.norm(a)
        else:
            a = rng.normal(size=3)
            a *= rng.uniform(0.0, 0.999) / np.linalg.norm(a)
        np.testing.assert_allclose(matrix_to_action(orientation_repr, action_to_matrix(orientation_repr, a)), a,
                                   atol=1e-9)
        if orientation_repr == "quat":
            for b in (0.3 * a, -a, -0.05 * a):
                np.testing.assert_allclose(action_to_matrix("quat", b), action_to_matrix("quat", a), atol=1e-12)


def test_axisangle_angle_is_pi_times_the_length() -> None:
    """``a = (0, 0, t)`` turns by ``pi t`` about z; beyond length 1 the angle runs past pi (the
    rotation is the one of the wrapped angle)."""
    for t in (0.0, 1e-9, 0.25, 0.5, -0.7, 1.0):
        np.testing.assert_allclose(action_to_matrix("axisangle", np.array([0.0, 0.0, t])),
                                   rotations.rotation_about((0, 0, 1), np.pi * t), atol=1e-12)
    a = np.array([1.0, 1.0, 0.0])  # length sqrt(2): pi sqrt(2) about (1, 1, 0) / sqrt(2)
    np.testing.assert_allclose(action_to_matrix("axisangle", a),
                               rotations.rotation_about((1, 1, 0), np.pi * np.sqrt(2)), atol=1e-12)


@pytest.mark.parametrize("orientation_repr", REPRS)
def test_step_kernel_equals_the_reference(orientation_repr: str) -> None:
    """The compiled :func:`apply_action` commands the rotation of :func:`action_to_matrix` (and
    its quaternion, up to sign) for actions in and beyond [-1, 1], in float32 and float64."""
    n = SIZES[orientation_repr]
    params = K.action_params(0.05, -np.ones(3), np.ones(3), 3, n, -1, None, np.zeros(0, np.int64), orientation_repr)
    rng = np.random.default_rng(2)
    cases = list(rng.uniform(-1.3, 1.3, (300, n)))
    cases += [np.zeros(n), np.full(n, 1e-13), np.eye(n)[0], -np.ones(n)]
    for i, x in enumerate(cases):
        for dtype in (np.float32, np.float64):
            a = np.r_[0.0, 0.0, 0.0, x].astype(dtype)
            rot, quat = np.full((3, 3), 7.0), np.full(4, 7.0)
            status = K.apply_action(a, *params, np.zeros(3), rot, quat, np.zeros(1))
            ref = action_to_matrix(orientation_repr, a[3:].astype(np.float64))
            if ref is None:  # a zero quaternion: reported, nothing written
                assert orientation_repr == "quat" and status == K.ACTION_ZERO_QUAT
                assert np.all(rot == 7.0) and np.all(quat == 7.0)
                continue
            if status == K.ACTION_DEGENERATE_6D:  # zero or parallel columns: only the last cases
                assert orientation_repr == "6d" and i >= 300  # (the env applies gram_schmidt's fallback)
                continue
            assert status == K.ACTION_OK
            np.testing.assert_allclose(rot, ref, atol=1e-12)
            want = np.zeros(4)
            mujoco.mju_mat2Quat(want, ref.reshape(9))
            np.testing.assert_allclose(quat * np.sign(quat @ want), want, atol=1e-9)


def test_action_params_refuses_a_length_that_is_not_the_representations() -> None:
    empty = np.zeros(0, np.int64)
    with pytest.raises(ValueError, match="'quat' has 4 entries, got rot_len=3"):
        K.action_params(0.05, -np.ones(3), np.ones(3), 3, 3, -1, None, empty, "quat")
    with pytest.raises(ValueError, match="orientation_repr: expected one of"):
        K.action_params(0.05, -np.ones(3), np.ones(3), 3, 4, -1, None, empty, "quaternion")
    with pytest.raises(ValueError, match="need an orientation_repr"):
        K.action_params(0.05, -np.ones(3), np.ones(3), 3, 4, -1, None, empty)


# ----------------------------------------------------------------------------- physics

#: env steps the palm is given to turn to the commanded orientation (it turns ~5 % of the
#: remaining angle a step, the authors' blend)
TURN_STEPS = 100


def _turn(orientation_repr: str, seed: int) -> tuple[float, float]:
    """Reset the ReachOrient env, command the goal orientation (no translation) for
    ``TURN_STEPS`` steps; the palm's angle to it (rad) before and after, measured in MuJoCo."""
    env = _reach_orient(orientation_repr)
    obs, _ = env.reset(seed=seed)
    target = rotations.matrix_from_rot6d(obs["desired_goal"][3:9])
    a = np.zeros(env.action_space.shape, np.float32)
    a[env.action_layout["orientation"]] = matrix_to_action(orientation_repr, target)
    palm = lambda: env.data.site_xmat[env._palm].reshape(3, 3)  # noqa: E731
    before = float(rotations.geodesic_angle(palm(), target))
    for _ in range(TURN_STEPS):
        obs, _, _, truncated, info = env.step(a)
        assert not truncated and "physics_error" not in info
    return before, float(rotations.geodesic_angle(palm(), target))


def test_the_palm_executes_the_commanded_rotation_in_every_representation() -> None:
    """In physics, the palm ends within the angle the 6D command reaches (about 1 % of the
    initial 0.26-1.04 rad after 100 steps), in every representation, on the same goals."""
    seeds = range(4)
    six = [_turn("6d", s) for s in seeds]
    assert all(before > 0.25 for before, _ in six)  # the goals need a real turn
    assert all(after < 0.02 * before for before, after in six), six
    for orientation_repr in REPRS[1:]:
        for s, (before6, after6) in zip(seeds, six):
            before, after = _turn(orientation_repr, s)
            assert before == pytest.approx(before6, abs=1e-12)
            assert after <= after6 + 1e-4, (orientation_repr, s, after, after6)


@pytest.mark.parametrize("orientation_repr", REPRS)
def test_scripted_reach_succeeds_in_every_representation(orientation_repr: str) -> None:
    """The scripted Reach policy emits each representation through its inverse map and reaches
    the goal pose at the 0.2 rad curriculum floor within the 50-step episode."""
    env = gym.make("DextGen/ParallelJawReachOrient-v2", orientation_repr=orientation_repr, disable_env_checker=True)
    env.unwrapped.angle_threshold = 0.2
    policy = reach_policy(env)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(50):
            obs, _, _, truncated, info = env.step(policy(obs))
            if truncated:
                break
        assert info["is_success"] == 1.0, (orientation_repr, seed)


def test_a_zero_quaternion_holds_the_palm() -> None:
    """A zero (or tiny) quaternion commands the measured palm orientation: finite steps, no
    physics error, and the palm stays where it is turned, while a real command turns it."""
    env = _reach_orient("quat")
    obs, _ = env.reset(seed=1)
    target = rotations.matrix_from_rot6d(obs["desired_goal"][3:9])
    turn = np.zeros(env.action_space.shape, np.float32)
    turn[3:7] = matrix_to_action("quat", target)
    for _ in range(10):  # turn part of the way (the palm is not at its home orientation)
        env.step(turn)
    palm = lambda: env.data.site_xmat[env._palm].reshape(3, 3).copy()  # noqa: E731
    for q in (np.zeros(4), np.full(4, 1e-12)):
        start = palm()
        hold = np.zeros(env.action_space.shape, np.float32)
        hold[3:7] = q
        for _ in range(10):
            before = palm()
            obs, _, _, truncated, info = env.step(hold)
            assert not truncated and "physics_error" not in info and np.all(np.isfinite(obs["observation"]))
            np.testing.assert_allclose(env._target_rot, before, atol=1e-12)  # the command: the palm
        assert rotations.geodesic_angle(start, palm()) < 0.01
    start = palm()
    for _ in range(10):
        env.step(turn)
    assert rotations.geodesic_angle(start, palm()) > 0.05  # (the control: a real command turns it)


def test_a_zero_rotation_vector_commands_the_identity() -> None:
    """axisangle: a zero vector is the identity rotation (finite, no special case)."""
    env = _reach_orient("axisangle")
    env.reset(seed=0)
    obs, _, _, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert not truncated and "physics_error" not in info and np.all(np.isfinite(obs["observation"]))
    np.testing.assert_array_equal(env._target_rot, np.eye(3))


# ----------------------------------------------------------------------------- the actor's head


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawReachOrient-v2", "DextGen/ParallelJawCubeOrient-v2"])
@pytest.mark.parametrize("orientation_repr", REPRS)
def test_actor_head_emits_valid_actions(env_id: str, orientation_repr: str) -> None:
    """The actor built from the env's layout has an orientation head of the representation's
    kind and size, emits finite actions in [-1, 1] of the env's size (6D: orthonormal columns),
    the rollouts' numpy twin emits the same, and the env steps them."""
    env = gym.make(env_id, orientation_repr=orientation_repr, disable_env_checker=True)
    u = env.unwrapped
    act_dim = env.action_space.shape[0]
    heads = parse_action_layout(u.action_layout, act_dim, u.orientation_repr)
    (orient,) = [h for h in heads if h.name == "orientation"]
    assert (orient.kind, orient.size) == ORIENTATION_HEADS[orientation_repr]
    obs_dim, goal_dim = env.observation_space["observation"].shape[0], env.observation_space["desired_goal"].shape[0]
    torch.manual_seed(0)
    actor = Actor(obs_dim + goal_dim, heads, hidden=(64, 64))
    assert actor._orient == orient  # (the pre-activation penalty's head)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(32, obs_dim)).astype(np.float32)
    goal = rng.normal(size=(32, goal_dim)).astype(np.float32)
    with torch.no_grad():
        a = actor(torch.from_numpy(np.concatenate([obs, goal], axis=1))).numpy()
    assert a.shape == (32, act_dim) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)
    r = a[:, orient.start:orient.stop]
    if orientation_repr == "6d":
        np.testing.assert_allclose((r[:, :3] ** 2).sum(1), 1.0, atol=1e-5)
        np.testing.assert_allclose((r[:, :3] * r[:, 3:]).sum(1), 0.0, atol=1e-5)
    o_norm, g_norm = Normalizer(obs_dim, clip=1e9), Normalizer(goal_dim, clip=1e9)  # (identity before any update)
    host = HostActor(actor, o_norm, g_norm)
    np.testing.assert_allclose(host(obs, goal), a, atol=1e-5)
    env.reset(seed=0)
    for row in a[:5]:  # each output commands the rotation its representation maps it to
        out, _, _, truncated, info = env.step(row)
        assert not truncated and "physics_error" not in info and np.all(np.isfinite(out["observation"]))
        ref = action_to_matrix(orientation_repr, row[orient.start:orient.stop])
        assert ref is not None and np.allclose(ref.T @ ref, np.eye(3), atol=1e-6) and np.linalg.det(ref) > 0.999
        np.testing.assert_allclose(u._target_rot, ref, atol=1e-6)


def test_parse_action_layout_refuses_a_head_of_the_wrong_size() -> None:
    layout = {"translation": slice(0, 3), "orientation": slice(3, 6)}
    with pytest.raises(ValueError, match="has 3 entries but orientation_repr 'quat' needs 4"):
        parse_action_layout(layout, 6, "quat")
    assert parse_action_layout(layout, 6, "axisangle")[1].kind == "axisangle"


# ----------------------------------------------------------------------------- bad names


@pytest.mark.parametrize("bad", ["quaternion", "axis_angle", "6D ", "", None, 6])
def test_a_bad_representation_name_lists_the_four(bad) -> None:
    listed = "expected one of '6d', 'euler', 'quat', 'axisangle'"
    with pytest.raises(ValueError, match=listed):
        GraspEnv("parallel_jaw", None, True, orientation_repr=bad)
    with pytest.raises(ValueError, match=listed):
        gym.make("DextGen/ParallelJawCubeOrient-v2", orientation_repr=bad, disable_env_checker=True)
    with pytest.raises(ValueError, match=listed):
        L.action_layout(True, bad, 0)
    with pytest.raises(ValueError, match=listed):
        matrix_to_action(bad, np.eye(3))
    if bad is not None:  # (None is the actor's default: 6d, for envs that do not name one)
        with pytest.raises(ValueError, match=listed):
            parse_action_layout({"translation": slice(0, 3), "orientation": slice(3, 9)}, 9, bad)


# ----------------------------------------------------------------------------- raw policy outputs

#: orientation entries a raw policy output can hold that describe no rotation, or only barely:
#: zero, tiny, saturated, far out of range (clipped), and per representation its own degenerate
#: cases (6D: parallel or zero columns)
_DEGENERATE = {
    "6d": [np.zeros(6), np.full(6, 1e-30), np.r_[1.0, 0, 0, 2.0, 0, 0], np.r_[0, 0, 0, 0, 1.0, 0],
           np.r_[1.0, 1.0, 1.0, -1.0, -1.0, -1.0]],
    "euler": [np.zeros(3), np.full(3, 1e-30)],
    "quat": [np.zeros(4), np.full(4, 1e-30), np.full(4, -1e-12), np.r_[0.0, 0.0, 0.0, 1e-10]],
    "axisangle": [np.zeros(3), np.full(3, 1e-30), np.r_[0.0, 0.0, 1e-13]],
}


def _is_rotation(r: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(r)) and np.allclose(r.T @ r, np.eye(3), atol=1e-9)
                and np.linalg.det(r) == pytest.approx(1.0, abs=1e-9))


@pytest.mark.parametrize("orientation_repr", REPRS)
def test_degenerate_orientation_entries_never_raise(orientation_repr: str) -> None:
    """Every raw policy output with finite entries is executed, whatever it says about the
    rotation: zero and tiny entries (a zero quaternion, a zero rotation vector, zero 6D
    columns), parallel 6D columns, saturated and far out-of-range values. Each step commands a
    rotation matrix (orthonormal, det 1) and ends with a finite observation and no physics
    error; none reaches the strict maps of :mod:`dextgen_ctrl.rotations` (which would raise)."""
    env = _reach_orient(orientation_repr)
    env.reset(seed=3)
    n = SIZES[orientation_repr]
    cases = _DEGENERATE[orientation_repr] + [np.ones(n), -np.ones(n), np.full(n, 1e30), np.full(n, -7.0)]
    for x in cases:
        a = np.zeros(env.action_space.shape, np.float32)
        a[3:3 + n] = x
        palm = env.data.site_xmat[env._palm].reshape(3, 3).copy()
        obs, r, terminated, truncated, info = env.step(a)
        assert not truncated and "physics_error" not in info, (orientation_repr, x, info)
        assert np.all(np.isfinite(obs["observation"])) and np.all(np.isfinite(obs["achieved_goal"]))
        assert _is_rotation(env._target_rot), (orientation_repr, x, env._target_rot)
        assert np.linalg.norm(env._target_quat) == pytest.approx(1.0)
        ref = action_to_matrix(orientation_repr, a[3:3 + n])  # (None: a zero quaternion, the palm holds)
        np.testing.assert_allclose(env._target_rot, palm if ref is None else ref, atol=1e-9)


@pytest.mark.parametrize("orientation_repr", REPRS)
def test_a_nan_orientation_entry_is_refused_by_name(orientation_repr: str) -> None:
    """A NaN or inf entry is no rotation in any representation: the env refuses it with its own
    error, which names the entry (``orientation[i]``), before any rotation map sees it; the
    physics does not advance and the next finite action steps as usual."""
    env = _reach_orient(orientation_repr)
    env.reset(seed=4)
    n = SIZES[orientation_repr]
    for i in range(n):
        for bad in (np.nan, np.inf):
            a = np.zeros(env.action_space.shape, np.float32)
            a[3 + i] = bad
            t, qpos = env.data.time, env.data.qpos.copy()
            with pytest.raises(ValueError, match=rf"action\[{3 + i}\] \(orientation\[{i}\]\) is {bad}: actions must "
                                                 r"be finite numbers in \[-1, 1\]"):
                env.step(a)
            assert env.data.time == t
            np.testing.assert_array_equal(env.data.qpos, qpos)
    obs, _, _, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert not truncated and "physics_error" not in info and np.all(np.isfinite(obs["observation"]))


@pytest.mark.parametrize("orientation_repr", REPRS)
def test_the_reference_map_refuses_what_the_env_refuses(orientation_repr: str) -> None:
    """:func:`action_to_matrix` (the kernel's reference) names a non-finite entry or a wrong
    number of entries, in every representation, as the env does."""
    n = SIZES[orientation_repr]
    for bad in (np.nan, np.inf, -np.inf):
        x = np.full(n, 0.5)
        x[n - 1] = bad
        with pytest.raises(ValueError, match=rf"orientation_repr '{orientation_repr}': expected finite entries"):
            action_to_matrix(orientation_repr, x)
    with pytest.raises(ValueError, match=rf"orientation_repr '{orientation_repr}': expected {n} entries, got shape"):
        action_to_matrix(orientation_repr, np.zeros(n + 1))


def test_compute_reward_never_raises_on_a_degenerate_goal_rotation() -> None:
    """``compute_reward`` reads goals from a replay buffer (HER): a zero or non-finite 6D there
    gives a reward (the tolerant Gram–Schmidt), not an exception; a regular goal is scored."""
    env = _reach_orient("quat")
    obs, _ = env.reset(seed=0)
    g = obs["desired_goal"].astype(np.float64)
    ag = np.tile(g, (4, 1))
    ag[1, 3:9] = 0.0  # zero columns
    ag[2, 3:9] = [1.0, 0, 0, 2.0, 0, 0]  # parallel columns
    ag[3, 3:9] = np.nan
    env.angle_threshold = 0.2
    r = env.compute_reward(ag, np.tile(g, (4, 1)), None)
    assert r.shape == (4,) and r[0] == 0.0 and set(r.tolist()) <= {0.0, -1.0}
    far = g.copy()
    far[3:9] = rotations.rot6d_from_matrix(rotations.rotation_about((0, 0, 1), 1.0)
                                           @ rotations.gram_schmidt(g[3:6], g[6:9]))
    assert env.compute_reward(far, g, None) == -1.0  # (the control: 1 rad off is scored as off)


# ----------------------------------------------------------------------------- the experiment


def test_the_orientation_heads_experiment_compares_the_four_on_one_task(tmp_path) -> None:
    """``experiments/orientation_heads.yaml``: one arm per representation, each on ReachOrient
    with the same config, seeds and budget (no early stop), the curriculum's tolerance drawn."""
    from policies.experiment import load_experiment, plan

    exp = load_experiment("orientation_heads")
    assert exp.threshold
    assert {a.name: a.env_kwargs for a in exp.arms} == {r: {"orientation_repr": r} for r in L.ORIENTATION_REPRS}
    assert {(a.env_id, a.config, tuple(a.set)) for a in exp.arms} == {
        ("DextGen/ParallelJawReachOrient-v2", exp.arms[0].config, ())}
    runs = plan(exp, "reduced", tmp_path)
    assert sorted((r.arm.name, r.seed) for r in runs) == sorted((r, s) for r in REPRS for s in (0, 1))
    assert len({(r.epochs, r.workers, tuple(sorted(r.overrides.items()))) for r in runs}) == 1
    assert runs[0].overrides["early_stop_success"] is None
