"""A diagnosis, not part of the library: ParallelJawCubeOrient-v2 with the goal's 6 orientation
entries held at a constant (the identity's 6D vector) in desired_goal and achieved_goal. At the
curriculum's first tolerance (pi) the reward is unchanged (any orientation counts), so this
asks whether those inputs alone slow the position stage of experiment 1 (docs/results/paper.md).

    PYTHONPATH=docs/results dextgen train --workers 2 --config configs/parallel_jaw_cube.yaml \
      --env orient_ablation:OrientAblation/CubeOrientConstGoal-v0 --seed 0 --out runs/orient_const_goal_s0
"""
import gymnasium as gym
import numpy as np
import dextgen_ctrl  # noqa: F401  (registers DextGen/...)

_CONST = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])


class ConstGoalOrientation(gym.Wrapper):
    def _fix(self, obs):
        obs = dict(obs)
        for k in ("desired_goal", "achieved_goal"):
            g = np.array(obs[k], copy=True)
            g[3:9] = _CONST
            obs[k] = g
        return obs

    def reset(self, **kw):
        obs, info = self.env.reset(**kw)
        return self._fix(obs), info

    def step(self, a):
        obs, r, term, trunc, info = self.env.step(a)
        return self._fix(obs), r, term, trunc, info


def _make(**kw):
    return ConstGoalOrientation(gym.make("DextGen/ParallelJawCubeOrient-v2", **kw))


gym.register("OrientAblation/CubeOrientConstGoal-v0", entry_point=_make, max_episode_steps=50)
