"""The peer of issue 28: Stable-Baselines3's TQC with hindsight replay on FetchPickAndPlace-v4.

Hyperparameters are rl-baselines3-zoo's for FetchPickAndPlace (``hyperparams/tqc.yml``): a
1M buffer, batch 1024, gamma 0.95, learning rate 1e-3, tau 0.05, HER "future" with 4 sampled
goals, 3 x 512 networks and 2 critics, one gradient step per env step. The run stops after
``--minutes`` of wall-clock; every ``--eval-every`` seconds it plays ``--eval-episodes``
deterministic test episodes and appends ``wall_s, env_steps, success_rate`` to
``OUT/metrics.csv`` (the clock includes those test episodes, as our trainer's ``wall_s``
does). Needs ``pip install stable-baselines3 sb3-contrib`` (not a project dependency).

    python docs/results/fetch_peer/sb3_tqc_her.py --minutes 45 --out /work/runs/peer_sb3_s0
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import dextgen_ctrl.envs.fetch_compat  # noqa: F401  (registers the Fetch ids on current MuJoCo)
from policies.host import cpu_model

ENV_ID = "FetchPickAndPlace-v4"
ZOO = dict(buffer_size=1_000_000, batch_size=1024, gamma=0.95, learning_rate=1e-3, tau=0.05,
           net_arch=[512, 512, 512], n_critics=2, goal_selection_strategy="future", n_sampled_goal=4)


def success_rate(model, env: gym.Env, episodes: int, seed: int) -> float:
    """Share of ``episodes`` deterministic episodes whose last step reports ``is_success``."""
    wins = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        wins += bool(info.get("is_success", 0.0))
    return wins / episodes


def main(argv: list[str] | None = None) -> int:
    from sb3_contrib import TQC
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=45.0, help="wall-clock budget (default 45)")
    p.add_argument("--out", type=Path, required=True, help="new folder for metrics.csv and run.json")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eval-every", type=float, default=180.0, help="seconds between evaluations")
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    a = p.parse_args(argv)
    if a.minutes <= 0 or a.eval_every <= 0 or a.eval_episodes < 1:
        p.error("--minutes and --eval-every must be > 0 and --eval-episodes >= 1")
    if a.out.exists() and any(a.out.iterdir()):
        p.error(f"--out {a.out} is not empty: name a new folder")
    a.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(a.threads)

    env, test_env = gym.make(ENV_ID), gym.make(ENV_ID)
    model = TQC("MultiInputPolicy", env, buffer_size=ZOO["buffer_size"], batch_size=ZOO["batch_size"],
                gamma=ZOO["gamma"], learning_rate=ZOO["learning_rate"], tau=ZOO["tau"],
                replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(goal_selection_strategy=ZOO["goal_selection_strategy"],
                                          n_sampled_goal=ZOO["n_sampled_goal"]),
                policy_kwargs=dict(net_arch=ZOO["net_arch"], n_critics=ZOO["n_critics"]),
                seed=a.seed, device="cpu", verbose=0)
    import sb3_contrib
    import stable_baselines3
    (a.out / "run.json").write_text(json.dumps({
        "env_id": ENV_ID, "algorithm": "TQC + HerReplayBuffer", "hyperparameters": ZOO, "seed": a.seed,
        "minutes": a.minutes, "threads": a.threads, "cpu_model": cpu_model(), "precision": "fp32",
        "stable_baselines3": stable_baselines3.__version__, "sb3_contrib": sb3_contrib.__version__,
        "torch": torch.__version__, "argv": sys.argv}, indent=2) + "\n")
    rows = open(a.out / "metrics.csv", "w", newline="")
    writer = csv.writer(rows)
    writer.writerow(["wall_s", "env_steps", "success_rate"])
    start = time.monotonic()

    class Clock(BaseCallback):
        """Evaluates every ``--eval-every`` seconds and stops the run at ``--minutes``."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = a.eval_every

        def _on_step(self) -> bool:
            elapsed = time.monotonic() - start
            over = elapsed >= a.minutes * 60
            if elapsed >= self.next_eval or over:
                rate = success_rate(self.model, test_env, a.eval_episodes, seed=10_000 + a.seed)
                writer.writerow([f"{time.monotonic() - start:.1f}", self.num_timesteps, f"{rate:.4f}"])
                rows.flush()
                print(f"{elapsed / 60:5.1f} min  {self.num_timesteps:7d} env steps  success {rate:.3f}", flush=True)
                self.next_eval += a.eval_every
            return not over

    model.learn(total_timesteps=10**8, callback=Clock())
    rows.close()
    model.policy.save(a.out / "policy.zip")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
