"""A diagnosis, not part of the library: does an Orient policy at tolerance pi succeed more
often when the goal orientation equals the cube's start orientation (as under HER, where the
relabelled goal's orientation is the cube's own) than with the env's random goal orientation?

    python docs/results/orient_goal_probe.py RUN [RUN ...] --episodes 200 --json

Each episode is played twice from the same reset seed (the same cube, palm and goal position):
once with the sampled goal, once with its orientation entries replaced by the cube's achieved
orientation at the reset. Success is the final step's is_success, at the policy's tolerance.
"""
import argparse
import json

import numpy as np

from policies.evaluate import load_policy


def play(policy, env, seed: int, goal=None) -> float:
    obs, info = env.reset(seed=seed, options={"goal": goal} if goal is not None else None)
    T = policy.episode_length or env.spec.max_episode_steps
    for _ in range(T):
        obs, r, term, trunc, info = env.step(policy.act(obs))
    return float(info["is_success"])


def probe(run: str, episodes: int, seed: int) -> dict:
    policy = load_policy(run)
    env = policy.make_env()
    sampled, matched = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        goal = np.array(obs["desired_goal"], copy=True)
        goal[3:9] = obs["achieved_goal"][3:9]
        sampled.append(play(policy, env, seed + i))
        matched.append(play(policy, env, seed + i, goal))
    env.close()
    s, m = np.array(sampled), np.array(matched)
    return {"run": run, "episodes": episodes, "seed": seed, "angle_threshold": policy.angle_threshold,
            "success_sampled_goal_orientation": float(s.mean()),
            "success_goal_orientation_is_cube_start": float(m.mean()),
            "both": float((s * m).mean()), "only_matched": float(((1 - s) * m).mean()),
            "only_sampled": float((s * (1 - m)).mean()), "policy_epoch": policy.epoch}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=10_000)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    for run in a.runs:
        r = probe(run, a.episodes, a.seed)
        print(json.dumps(r) if a.json else r, flush=True)


if __name__ == "__main__":
    main()
