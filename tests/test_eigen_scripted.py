"""The scripted grasp of a hand that acts through eigengrasps (dextgen_ctrl.eigen_grasp): the
ShadowHand sphere grasp in the weights of the 7 human eigengrasps lifts the sphere through the
env's own ``step`` and holds it in the air through the carry to a high goal; the weights are
refused for any other eigengrasp file, count or hand."""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from dextgen_ctrl.eigen_grasp import EIGEN_GRASPS, EigenGrasp, eigen_grasp_for
from dextgen_ctrl.eigen_grasp_search import HIGH_GOAL, high_goal_seeds, lift_episodes, search_closed_weights
from dextgen_ctrl.hand_maps import EIGENGRASP_DIR
from dextgen_ctrl.scripted_env import EnvPickPolicy

GRASP = EIGEN_GRASPS[("shadow", "sphere")]
#: seeds with a high goal (only a held lift reaches it) among those of the measure in
#: dextgen_ctrl.eigen_grasp's docstring (0-29); the grasp before the hold search lifted the
#: sphere on each but dropped it within 15 steps of the carry on most
LIFT_SEEDS = (3, 4, 7, 8, 11)


@pytest.fixture(scope="module")
def env():
    e = gym.make("DextGen/ShadowSphere-v2", n_eigengrasps=7)  # as the eigengrasps_7 runs build it
    yield e
    e.close()


def test_eigengrasp_grasp_holds_the_sphere(env) -> None:
    """Through the env's own ``step``, the sphere rises more than LIFTED_HEIGHT (3 cm) above
    its start on each seed, is still 3 cm up 15 steps after the carry began (held) on all but
    at most one, and reaches its goal in the air on all but at most one."""
    eps = lift_episodes(env, GRASP, LIFT_SEEDS)
    assert all(e["high_goal"] for e in eps), eps  # (the seeds still draw high goals)
    assert all(e["lifted"] for e in eps), eps
    assert sum(e["held"] for e in eps) >= len(eps) - 1, eps
    assert sum(e["success"] for e in eps) >= len(eps) - 1, eps


def test_high_goal_seeds_draw_goals_in_the_air(env) -> None:
    """The search's seeds: each one's goal lies HIGH_GOAL above the object's start; reproducible."""
    seeds = high_goal_seeds(env, 3, np.random.default_rng(0))
    assert seeds == high_goal_seeds(env, 3, np.random.default_rng(0))
    assert all(10**6 <= s < 2 * 10**6 for s in seeds)
    ol = env.unwrapped.observation_layout
    for s in seeds:
        obs, _ = env.reset(seed=s)
        assert obs["desired_goal"][2] > obs["observation"][ol["object_pos"]][2] + HIGH_GOAL, s


def test_search_refuses_bad_sizes(env) -> None:
    with pytest.raises(ValueError, match=r"search_closed_weights: expected .* got 2, 3, 4, 1"):
        search_closed_weights(env, GRASP, iterations=2, population=3, elite=4, episodes=1)


def test_hand_that_does_not_close_lifts_nothing(env) -> None:
    """The same episodes with the closed weights replaced by the open ones: nothing rises, so
    the lifts above come from the closed weights."""
    limp = dataclasses.replace(GRASP, closed=GRASP.open)
    eps = lift_episodes(env, limp, LIFT_SEEDS[:2])
    assert not any(e["lifted"] for e in eps), eps


def test_policy_sends_the_weights_as_the_hand_action(env) -> None:
    act = EnvPickPolicy(env)
    assert act.params.open.shape == (7,)
    np.testing.assert_allclose(act.params.open, GRASP.open)
    np.testing.assert_allclose(act.params.closed, GRASP.closed)
    obs, _ = env.reset(seed=0)
    a = act(obs)
    np.testing.assert_allclose(a[env.unwrapped.action_layout["hand"]], GRASP.open, atol=1e-6)


@pytest.mark.parametrize("kwargs, pattern", [
    ({"n_eigengrasps": 5}, r"shadow.json with n_eigengrasps=7; this env's hand acts through .*n_eigengrasps=5"),
    ({"eigengrasps": str(EIGENGRASP_DIR / "shadow_synthetic.json"), "n_eigengrasps": 7},
     r"shadow.json with n_eigengrasps=7; this env's hand acts through .*shadow_synthetic.json"),
])
def test_weights_refused_for_other_eigengrasps(kwargs: dict, pattern: str) -> None:
    e = gym.make("DextGen/ShadowSphere-v2", **kwargs)
    with pytest.raises(ValueError, match=r"EnvPickPolicy on the shadow hand and the sphere: .*" + pattern):
        EnvPickPolicy(e)
    with pytest.raises(ValueError, match=pattern):
        GRASP.check(e.unwrapped._hand_map)


def test_refusals_name_what_is_wrong() -> None:
    cube = gym.make("DextGen/ShadowCube-v2", n_eigengrasps=7)
    with pytest.raises(ValueError, match=r"no scripted eigengrasp grasp for the shadow hand and the cube; "
                                         r"there is one for the shadow hand and the sphere"):
        EnvPickPolicy(cube)
    per_actuator = gym.make("DextGen/ShadowSphere-v2")
    with pytest.raises(ValueError, match="acts through per-actuator commands"):
        eigen_grasp_for(per_actuator.unwrapped._hand_map, "shadow", "sphere")
    with pytest.raises(ValueError, match="eigen_grasp is for a hand that acts through eigengrasps"):
        EnvPickPolicy(per_actuator, eigen_grasp=GRASP)


@pytest.mark.parametrize("change, pattern", [
    ({"closed": (0.1,) * 6}, r"EigenGrasp.closed: expected 7 eigengrasp weights \(n_eigengrasps=7\), got shape \(6,\)"),
    ({"open": (0.0,) * 6 + (1.5,)}, r"EigenGrasp.open: expected finite weights in \[-1, 1\]"),
    ({"closed": (0.0,) * 6 + (float("nan"),)}, r"EigenGrasp.closed: expected finite weights"),
    ({"n_eigengrasps": 0}, r"EigenGrasp.n_eigengrasps: expected an integer >= 1, got 0"),
    ({"spec": None}, r"EigenGrasp.spec: expected a GraspSpec, got NoneType"),
])
def test_bad_eigen_grasp_fields(change: dict, pattern: str) -> None:
    fields = {f.name: getattr(GRASP, f.name) for f in dataclasses.fields(EigenGrasp)}
    with pytest.raises(ValueError, match=pattern):
        EigenGrasp(**{**fields, **change})
