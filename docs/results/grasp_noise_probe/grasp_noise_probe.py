"""Does the trainer's exploration noise keep a grasped start grasped? A probe of issue 27.

Half of the aided runs' training episodes start with the sphere grasped and lifted
(``start_grasped: 0.5``). What those episodes teach depends on whether the grasp survives the
exploration: the env's scripted grasp, which made the start, goes on from its carry phase (it
carries the sphere to the goal and holds it there), and the trainer's noise is added as in a rollout (Gaussian ``noise_eps`` on every entry; with
probability ``random_eps`` the whole action uniform in [-1, 1]), on all of the action or on the
hand's or the palm's part alone, or with the trainer's ``head_noise`` shares. Printed per env and noise setting (JSON lines): the success
rate, and on the high goals (only a held sphere reaches them) the share still held 3 cm above
its resting height at the end and the success.

    python docs/results/grasp_noise_probe/grasp_noise_probe.py --episodes 40
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

import dextgen_ctrl  # noqa: F401  (registers the envs, installs the grasped-start policy)
from policies.ddpg import head_noise_scale
from policies.grasp_metrics import LIFT_M
from policies.networks import parse_action_layout

ENVS = {"barrett": ("DextGen/BarrettSphere-v2", {}),
        "shadow_eig7": ("DextGen/ShadowSphere-v2", {"n_eigengrasps": 7})}
#: setting -> (Gaussian noise_eps, random_eps, the share of both each action part gets: the
#: trainer's ``head_noise``, policies.ddpg.head_noise_scale; parts not named get 1)
NOISES = {"none": (0.0, 0.0, {}),
          "gaussian 0.2, hand only": (0.2, 0.0, {"translation": 0.0, "orientation": 0.0}),
          "gaussian 0.2, palm only": (0.2, 0.0, {"hand": 0.0}),
          "gaussian 0.2": (0.2, 0.0, {}),
          "random 0.3 only": (0.0, 0.3, {}),
          "training (0.2, random 0.3)": (0.2, 0.3, {}),
          "training, head_noise hand 0": (0.2, 0.3, {"hand": 0.0}),
          "training, head_noise hand 0, orientation 0": (0.2, 0.3, {"hand": 0.0, "orientation": 0.0}),
          "training, head_noise hand 0.25": (0.2, 0.3, {"hand": 0.25}),
          "gaussian 0.2, random 0.1, head_noise hand 0": (0.2, 0.1, {"hand": 0.0}),
          "gaussian 0.1, random 0.1, head_noise hand 0": (0.1, 0.1, {"hand": 0.0}),
          "gaussian 0.1, random 0.0, head_noise hand 0": (0.1, 0.0, {"hand": 0.0}),
          "gaussian 0.1, random 0.1": (0.1, 0.1, {}),
          "gaussian 0.05, random 0.0, head_noise hand 0": (0.05, 0.0, {"hand": 0.0}),
          "gaussian 0.05, random 0.0": (0.05, 0.0, {}),
          "gaussian 0.05, random 0.05, head_noise hand 0": (0.05, 0.05, {"hand": 0.0})}


def probe(name: str, episodes: int, seed: int, noise_eps: float, random_eps: float, shares: dict) -> dict:
    env_id, kw = ENVS[name]
    rest = gym.make(env_id, **kw)
    obs, _ = rest.reset(seed=seed)
    ol = rest.unwrapped.observation_layout
    rest_z = float(obs["observation"][ol["object_pos"]][2])
    rest.close()
    env = gym.make(env_id, **kw, start_grasped=1.0)
    u = env.unwrapped
    script = u._start_script  # (after a reset: in its carry phase, holding the grasp)
    heads = parse_action_layout(u.action_layout, env.action_space.shape[0], getattr(u, "orientation_repr", None))
    scale = head_noise_scale(heads, shares)  # the trainer's per-entry shares (None: all 1)
    scale = np.ones(env.action_space.shape, np.float32) if scale is None else scale
    rng = np.random.default_rng(seed)
    high = high_held = high_wins = wins = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            a = script(obs)
            noise = noise_eps * rng.standard_normal(a.shape)
            if rng.random() < random_eps:
                a = a + scale * (rng.uniform(-1, 1, a.shape) - a)
            else:
                a = a + scale * noise
            a = np.clip(a, -1, 1).astype(np.float32)
            obs, _, term, trunc, info = env.step(a)
            done = term or trunc
        win = bool(info.get("is_success", 0.0))
        wins += win
        if obs["desired_goal"][2] > rest_z + u.distance_threshold:  # a high goal: only a held sphere reaches it
            high += 1
            high_held += float(obs["observation"][ol["object_pos"]][2]) >= rest_z + LIFT_M
            high_wins += win
    env.close()
    return {"env": name, "episodes": episodes, "success": wins / episodes, "high_goals": high,
            "high_held": high_held / max(high, 1), "high_success": high_wins / max(high, 1)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=40)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    p.add_argument("--settings", nargs="+", choices=list(NOISES), help="only these noise settings")
    a = p.parse_args()
    for name in a.envs:
        for label, (ne, re, shares) in NOISES.items():
            if a.settings and label not in a.settings:
                continue
            print(json.dumps({"setting": label, **probe(name, a.episodes, a.seed, ne, re, shares)}), flush=True)


if __name__ == "__main__":
    main()
