"""What a cube policy does: greedy episodes with the checks of a learning run that stalls.

    python docs/results/diagnose_cube.py RUN [--episodes 30]

Prints the success, the success on goals the initial state already satisfies (goal = the
cube's start), how often the cube was lifted (3 cm) or moved (2 cm), the closest palm-cube
distance, the palm's angle from facing down at the end, and the run's last Q values.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import gymnasium as gym  # noqa: E402

import dextgen_ctrl  # noqa: E402,F401  (registers the ids)
from dextgen_ctrl.rotations import matrix_from_rot6d  # noqa: E402
from policies.evaluate import load_policy  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("--episodes", type=int, default=30)
    args = p.parse_args()
    torch.set_num_threads(1)
    pol = load_policy(args.run)
    env = gym.make(pol.env_id)
    u = env.unwrapped
    ol = u.observation_layout
    n = args.episodes
    succ = trivial = lifted = moved = 0
    closest, angle = [], []
    for ep in range(n):
        obs, _ = env.reset(seed=1000 + ep)
        o0 = obs["observation"][ol["object_pos"]].copy()
        near, top = 1.0, o0[2]
        for _ in range(50):
            obs, _, _, _, info = env.step(pol.act(obs))
            o = obs["observation"]
            near = min(near, float(np.linalg.norm(o[ol["palm_pos"]] - o[ol["object_pos"]])))
            top = max(top, float(o[ol["object_pos"]][2]))
        rot = matrix_from_rot6d(o[ol["palm_rot6d"]])
        angle.append(np.degrees(np.arccos(np.clip((np.trace(rot.T @ u.home_rotation) - 1) / 2, -1, 1))))
        closest.append(near)
        succ += info["is_success"]
        lifted += top > o0[2] + 0.03
        moved += np.linalg.norm(o[ol["object_pos"]] - o0) > 0.02
        obs, _ = env.reset(seed=1000 + ep)
        obs, _ = env.reset(seed=1000 + ep, options={"goal": obs["achieved_goal"].copy()})
        for _ in range(50):
            obs, _, _, _, info = env.step(pol.act(obs))
        trivial += info["is_success"]
    print(f"epoch {pol.epoch}: success {succ / n:.2f}, on goals met at the start {trivial / n:.2f}, "
          f"lifted {lifted / n:.2f}, moved {moved / n:.2f}")
    print(f"closest palm-cube distance, median {np.median(closest):.3f} m; palm from facing down at the end, "
          f"median {np.median(angle):.0f} deg")
    ck_path = args.run / "checkpoint.pt"
    if ck_path.is_file():
        ck = torch.load(ck_path, map_location="cpu", weights_only=False)
        print("last epochs (epoch, success, mean Q, critic loss):",
              [(r["epoch"], r["success_rate"], round(r["mean_q"], 2), round(r["critic_loss"], 4)) for r in ck["metrics"][-3:]])
    return 0


if __name__ == "__main__":
    sys.exit(main())
