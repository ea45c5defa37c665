"""A seeded rollout of the three sphere/cube envs, saved for a bit-exact comparison of two trees.

    python docs/results/redesign_check/seeded_rollout.py OUT.npz          # in each tree
    python docs/results/redesign_check/seeded_rollout.py --compare A.npz B.npz

Each env: reset with seed 3, then 30 uniform random actions (generator seed 0); the
observations, goals, rewards and flags of every step. A refactor that changes no behaviour
gives the same bytes.
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

ENVS = ("DextGen/ParallelJawCube-v2", "DextGen/BarrettSphere-v2", "DextGen/ShadowSphere-v2")


def rollout(path: str) -> None:
    import dextgen_ctrl  # noqa: F401  (registers the envs)

    out = {}
    for eid in ENVS:
        env = gym.make(eid)
        rng = np.random.default_rng(0)
        obs, _ = env.reset(seed=3)
        tag = eid.split("/")[1]
        seq = {k: [v] for k, v in obs.items()}
        flags = []
        for _ in range(30):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            for k, v in obs.items():
                seq[k].append(v)
            flags.append([r, float(term), float(trunc), info["is_success"]])
        out.update({f"{tag}/{k}": np.array(v) for k, v in seq.items()})
        out[f"{tag}/step"] = np.array(flags)
        env.close()
    np.savez(path, **out)
    print(f"wrote {path}: {len(out)} arrays")


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    if sorted(a.files) != sorted(b.files):
        print(f"different arrays: {sorted(a.files)} / {sorted(b.files)}")
        return 1
    bad = [k for k in a.files if a[k].shape != b[k].shape or a[k].tobytes() != b[k].tobytes()]
    print(f"{len(a.files)} arrays compared, {len(bad)} differ {bad}")
    return 1 if bad else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", help="where to save the rollout (.npz)")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two saved rollouts bit for bit")
    a = p.parse_args()
    if a.compare:
        return compare(*a.compare)
    if not a.out:
        p.error("give OUT.npz or --compare A B")
    rollout(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
