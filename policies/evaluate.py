"""Load a trained policy and run greedy evaluation episodes.

>>> from policies.evaluate import load_policy
>>> policy = load_policy("runs/reach")           # a run directory or a policy.pt file
>>> env = policy.make_env(render_mode="rgb_array")
>>> obs, info = env.reset(seed=0)
>>> obs, r, term, trunc, info = env.step(policy.act(obs))

``dextgen eval --policy RUN --episodes 160 --json`` prints one JSON object with
``success_rate``, ``episodes``, ``mean_return`` and more.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from dextgen_common.flags import json_dict

from .grasp_metrics import GraspCounts, count_episodes, height_probe
from .host_actor import HostActor
from .jsonout import dumps
from .networks import Actor, HeadSpec
from .normalizer import Normalizer
from .policy_file import check_action_digest, read_policy
from .rollout import make_env

__all__ = ["Policy", "load_policy", "evaluate", "main"]


class Policy:
    """A trained deterministic actor with its normalisers: ``act(obs_dict) -> action``."""

    def __init__(self, payload: dict, device: str | torch.device = "cpu"):
        self.device = torch.device(device)
        self.heads = [HeadSpec.from_list(h) for h in payload["heads"]]
        self.obs_dim, self.goal_dim, self.act_dim = (int(payload[k]) for k in ("obs_dim", "goal_dim", "act_dim"))
        self.actor = Actor(self.obs_dim + self.goal_dim, self.heads, list(payload["hidden"])).to(self.device)
        self.actor.load_state_dict(payload["actor"])
        self.actor.eval()
        self.o_norm = Normalizer.from_state_dict(payload["o_norm"], self.device)
        self.g_norm = Normalizer.from_state_dict(payload["g_norm"], self.device)
        self._host = HostActor(self.actor, self.o_norm, self.g_norm) if self.device.type == "cpu" else None
        low = np.asarray(payload["action_low"], np.float64)
        high = np.asarray(payload["action_high"], np.float64)
        finite = np.isfinite(low) & np.isfinite(high)
        self.action_scale = np.where(finite, (high - low) / 2.0, 1.0).astype(np.float32)
        self.action_offset = np.where(finite, (high + low) / 2.0, 0.0).astype(np.float32)
        self.env_id: str = payload["env_id"]
        self.env_kwargs: dict = json.loads(payload["env_kwargs"]) if payload.get("env_kwargs") else {}
        self.angle_threshold: float | None = payload.get("angle_threshold")
        self.orientation_repr: str | None = payload.get("orientation_repr")
        self.observation_layout: dict = payload.get("observation_layout") or {}
        self.episode_length: int = int(payload.get("episode_length") or 0)
        self.epoch: int = int(payload.get("epoch") or 0)
        self.train_success_rate = payload.get("success_rate")
        self.action_digest: str | None = payload.get("action_digest")

    def check_env(self, env) -> None:
        """Raise a ``ValueError`` when ``env``'s observation, goal or action size differs from
        the policy's (a policy of another env)."""
        space = env.observation_space
        try:
            sizes = {"observation": int(np.prod(space["observation"].shape)),
                     "desired_goal": int(np.prod(space["desired_goal"].shape)),
                     "action": int(np.prod(env.action_space.shape))}
        except (KeyError, TypeError, AttributeError):
            raise ValueError(f"env {_env_name(env)}: not a goal env (a Dict observation with 'observation' and "
                             f"'desired_goal'); the policy was trained on {self.env_id}") from None
        want = {"observation": self.obs_dim, "desired_goal": self.goal_dim, "action": self.act_dim}
        diff = [f"{k} {sizes[k]} (policy: {want[k]})" for k in want if sizes[k] != want[k]]
        if diff:
            raise ValueError(f"env {_env_name(env)} does not fit this policy, trained on {self.env_id}: "
                             f"sizes {', '.join(diff)}")
        check_action_digest(self.action_digest, getattr(getattr(env, "unwrapped", env), "action_digest", None),
                            f"env {_env_name(env)}")

    @torch.no_grad()
    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Greedy action in env units for one observation dict (or a batch with a leading axis)."""
        try:
            o = np.asarray(obs["observation"], np.float32)
            g = np.asarray(obs["desired_goal"], np.float32)
        except (KeyError, TypeError, IndexError):
            raise ValueError(f"policy of {self.env_id}: expected a goal-env observation dict with 'observation' "
                             f"and 'desired_goal', got {type(obs).__name__}") from None
        fits_o = (o.ndim >= 1 and o.shape[-1] == self.obs_dim) or o.size == self.obs_dim
        fits_g = (g.ndim >= 1 and g.shape[-1] == self.goal_dim) or g.size == self.goal_dim
        if not (fits_o and fits_g and o.size // self.obs_dim == g.size // self.goal_dim):
            raise ValueError(f"policy of {self.env_id} (observation {self.obs_dim}, goal {self.goal_dim} values) "
                             f"got an observation of shape {o.shape} and a goal of shape {g.shape}: is this the "
                             f"env it was trained on?")
        single = o.ndim == 1
        o, g = o.reshape(-1, self.obs_dim), g.reshape(-1, self.goal_dim)
        if self._host is not None:
            a = self._host(o, g) * self.action_scale + self.action_offset
        else:
            x = torch.cat(
                (self.o_norm.normalize_torch(torch.as_tensor(o, device=self.device)),
                 self.g_norm.normalize_torch(torch.as_tensor(g, device=self.device))), dim=-1)
            a = self.actor(x).cpu().numpy() * self.action_scale + self.action_offset
        return a[0] if single else a

    __call__ = act

    def make_env(self, **kwargs):
        """The env this policy was trained on (``kwargs`` override its env kwargs), with the
        curriculum's final ``angle_threshold`` applied when the env has one."""
        return _policy_env(self, self.env_id, {**self.env_kwargs, **kwargs}, self.angle_threshold)[0]


def _policy_env(policy: Policy, env_id: str, kwargs: dict, angle_threshold: float | None):
    """``(env, threshold)``: the env ``env_id`` made with ``kwargs``, refused (closed, ValueError)
    where it does not fit ``policy``, and ``angle_threshold`` set on it when given and the env
    has one (the threshold set, else ``None``)."""
    env = make_env(env_id, kwargs)
    try:
        policy.check_env(env)
    except ValueError:
        env.close()
        raise
    if angle_threshold is None or not hasattr(env.unwrapped, "angle_threshold"):
        return env, None
    env.unwrapped.angle_threshold = float(angle_threshold)
    return env, angle_threshold


def _env_name(env) -> str:
    spec = getattr(env, "spec", None)
    return repr(spec.id) if spec is not None else type(getattr(env, "unwrapped", env)).__name__


def load_policy(run: str | Path, device: str | torch.device = "cpu") -> Policy:
    """Load ``RUN/policy.pt`` (or a ``policy.pt`` path) as a :class:`Policy`."""
    path, payload = read_policy(run)
    try:
        return Policy(payload, device)
    except KeyError as e:
        raise ValueError(f"{path}: field {e.args[0]!r} missing; expected a policy file written by policies") from None
    except RuntimeError as e:  # the actor's weights do not fit its recorded sizes
        raise ValueError(f"{path}: the actor does not load ({e})") from None


def evaluate(
    policy: Policy,
    episodes: int = 160,
    seed: int = 0,
    env_id: str | None = None,
    env_kwargs: dict | None = None,
    angle_threshold: float | None = None,
) -> dict[str, Any]:
    """Greedy episodes; success is the final step's ``info['is_success']``. ``episodes >= 1``;
    an env whose sizes differ from the policy's is refused (``ValueError``)."""
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"--episodes: expected an integer >= 1, got {episodes!r}")
    env_id = env_id or policy.env_id
    kwargs = {**policy.env_kwargs, **(env_kwargs or {})}
    env, thr = _policy_env(policy, env_id, kwargs,
                           angle_threshold if angle_threshold is not None else policy.angle_threshold)
    T = policy.episode_length or (env.spec.max_episode_steps if env.spec else 0) or 10**9
    successes, returns, lengths = [], [], []
    probe, counts = height_probe(env), GraspCounts()
    t0 = time.perf_counter()
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        ags, goal = [obs["achieved_goal"].reshape(-1)], obs["desired_goal"].reshape(1, 1, -1)
        ret, succ, t = 0.0, 0.0, 0
        for t in range(1, T + 1):
            obs, r, term, trunc, info = env.step(policy.act(obs))
            ags.append(obs["achieved_goal"].reshape(-1))
            ret += float(r)
            succ = float(info.get("is_success", 0.0))
            if term or trunc:
                break
        successes.append(succ)
        returns.append(ret)
        lengths.append(t)
        counts = counts + count_episodes(np.stack(ags)[None], goal, np.array([t]), np.array([succ]), probe)
    env.close()
    rates = counts.rates()
    return {
        "env_id": env_id,
        "env_kwargs": kwargs,
        "episodes": episodes,
        "success_rate": float(np.mean(successes)),
        # a pusher shows success_high 0 and lift_rate 0 (policies.grasp_metrics); None: the env
        # does not declare the object's height, or no goal of that kind was drawn
        "success_high": rates["success_high"],
        "success_low": rates["success_low"],
        "high_goals": int(counts.high) if probe else None,
        "lift_rate": rates["lift_rate"],
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "mean_length": float(np.mean(lengths)),
        "angle_threshold": thr,
        "seed": seed,
        "policy_epoch": policy.epoch,
        "wall_s": round(time.perf_counter() - t0, 3),
    }


def build_parser(prog: str = "dextgen eval") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Greedy evaluation of a trained policy.")
    p.add_argument("--policy", required=True, metavar="RUN", help="run directory or policy.pt")
    p.add_argument("--episodes", type=int, default=160)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env", dest="env_id", help="evaluate on another env id (default: the training env)")
    p.add_argument("--env-kwargs", help="JSON dict overriding the training env kwargs")
    p.add_argument("--threshold", type=float, help="angle_threshold for Orient tasks (default: final curriculum value)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        kw = json_dict(args.env_kwargs, "--env-kwargs")
        policy = load_policy(args.policy, args.device)
        res = evaluate(policy, args.episodes, args.seed, args.env_id, kw, args.threshold)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    res["policy"] = str(args.policy)
    if args.json:
        print(dumps(res))
    else:
        line = (f"{res['env_id']}: success {res['success_rate']:.3f} over {res['episodes']} episodes, "
                f"mean return {res['mean_return']:.2f}")
        if res["lift_rate"] is not None:
            fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
            line += (f"; high goals {fmt(res['success_high'])} ({res['high_goals']}), "
                     f"low goals {fmt(res['success_low'])}, lifted {res['lift_rate']:.3f}")
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
