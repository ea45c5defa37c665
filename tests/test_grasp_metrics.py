"""The grasp measures: success split by goal height and the lift rate tell a pusher from a grasper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dextgen_ctrl  # noqa: F401  (registers the ids)
from dextgen_ctrl.scripted_env import EnvPickPolicy
from policies.grasp_metrics import LIFT_M, GraspCounts, count_episodes, height_probe


def _episode(z: list[float], goal_z: float) -> tuple[np.ndarray, np.ndarray]:
    ag = np.zeros((1, len(z), 3), np.float32)
    ag[0, :, 2] = z
    g = np.zeros((1, len(z) - 1, 3), np.float32)
    g[0, :, 2] = goal_z
    return ag, g


def test_counts_split_by_goal_height_and_lift() -> None:
    probe = (2, 0.05)
    # a push to a low goal: success, no lift
    ag, g = _episode([0.02, 0.02, 0.021], 0.04)
    push = count_episodes(ag, g, np.array([2]), np.array([1.0]), probe)
    assert (push.low, push.low_successes, push.high, push.lifted) == (1, 1, 0, 0)
    # a lift to a high goal: high success and a lift
    ag, g = _episode([0.02, 0.04, 0.02 + LIFT_M + 0.1], 0.2)
    lift = count_episodes(ag, g, np.array([2]), np.array([1.0]), probe)
    assert (lift.high, lift.high_successes, lift.low, lift.lifted) == (1, 1, 0, 1)
    # a rise after the episode ended (beyond its length) is not a lift
    ag, g = _episode([0.02, 0.02, 0.5], 0.2)
    late = count_episodes(ag, g, np.array([1]), np.array([0.0]), probe)
    assert late.lifted == 0 and late.high == 1 and late.high_successes == 0
    rates = (push + lift + late).rates()
    assert rates == {"success_rate": 2 / 3, "success_high": 0.5, "success_low": 1.0, "lift_rate": 1 / 3}
    assert GraspCounts.from_array((push + lift).as_array()) == push + lift


def test_without_a_probe_only_success_is_counted() -> None:
    ag, g = _episode([0.0, 0.5], 0.5)
    c = count_episodes(ag, g, np.array([1]), np.array([1.0]), None)
    assert c.rates() == {"success_rate": 1.0, "success_high": None, "success_low": None, "lift_rate": None}
    assert height_probe(gym.make("DextGen/ParallelJawReach-v2")) is None


def _run(env: gym.Env, act, seed: int) -> GraspCounts:
    obs, _ = env.reset(seed=seed)
    ags, goal = [obs["achieved_goal"]], obs["desired_goal"][None, None]
    info = {}
    for _ in range(50):
        obs, _, _, _, info = env.step(act(obs))
        ags.append(obs["achieved_goal"])
    return count_episodes(np.stack(ags)[None], goal, np.array([50]), np.array([info["is_success"]]),
                          height_probe(env))


@pytest.mark.parametrize("env_id", ["DextGen/ParallelJawCube-v2", "DextGen/BarrettSphere-v2"])
def test_the_scripted_grasp_lifts_and_a_still_hand_does_not(env_id: str) -> None:
    env = gym.make(env_id)
    assert height_probe(env) == (2, env.unwrapped.distance_threshold)
    scripted = EnvPickPolicy(env)
    grasp = GraspCounts()
    for seed in range(3):
        scripted.reset()
        grasp = grasp + _run(env, scripted, seed)
    assert grasp.lifted == 3 and grasp.successes == 3
    still = GraspCounts()
    for seed in range(3):
        still = still + _run(env, lambda o: np.zeros(env.action_space.shape, np.float32), seed)
    assert still.lifted == 0 and still.high_successes == 0


def test_a_changed_eigengrasp_file_changes_the_action_digest_and_is_refused(tmp_path) -> None:
    import json

    from dextgen_ctrl.envs.grasp_env import default_eigengrasp_file
    from policies.evaluate import Policy

    src = json.loads(default_eigengrasp_file("shadow").read_text())
    swapped = dict(src, components=[[-x for x in src["components"][1]], src["components"][0], *src["components"][2:]])
    (tmp_path / "same.json").write_text(json.dumps(src))
    (tmp_path / "swapped.json").write_text(json.dumps(swapped))
    digest = {name: gym.make("DextGen/ShadowSphere-v2", eigengrasps=str(tmp_path / f"{name}.json"),
                             n_eigengrasps=7).unwrapped.action_digest for name in ("same", "swapped")}
    default = gym.make("DextGen/ShadowSphere-v2", n_eigengrasps=7).unwrapped.action_digest
    assert digest["same"] == default != digest["swapped"]
    assert gym.make("DextGen/ShadowSphere-v2").unwrapped.action_digest != default  # 20 joints: another action

    env = gym.make("DextGen/ShadowSphere-v2", eigengrasps=str(tmp_path / "swapped.json"), n_eigengrasps=7)
    pol = Policy.__new__(Policy)  # only what check_env reads
    u = env.unwrapped
    pol.obs_dim, pol.goal_dim = u.observation_space["observation"].shape[0], u.observation_space["desired_goal"].shape[0]
    pol.act_dim, pol.env_id, pol.action_digest = env.action_space.shape[0], "DextGen/ShadowSphere-v2", default
    with pytest.raises(ValueError, match="eigengrasp file changed"):
        pol.check_env(env)
    pol.action_digest = digest["swapped"]
    pol.check_env(env)  # the same basis: accepted
