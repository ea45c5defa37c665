"""What a cube policy does: greedy episodes with the checks of a learning run that stalls.

    python docs/results/diagnose_cube.py RUN [--episodes 30]

Prints the success, split by where the goal is (low: within the 0.05 m success radius of the
table height, so a push or roll can meet it; high: above that, only a lift can), the success
on goals the initial state already satisfies (goal = the object's start), how often the object
was lifted (3 cm) or moved (2 cm), the closest palm-object distance, the palm's angle from
facing down at the end, and the run's last Q values. Works for any grasp env, not only the cube: the env is built as
``dextgen eval`` builds it (the policy's env kwargs: eigengrasps, orientation repr).
Each failure is classed by what the object did: ``untouched`` (moved < 2 cm), ``pushed``
(moved, never 3 cm up), ``dropped`` (lifted, back on the table at the end), ``held_off_goal``
(lifted and still up at the end, but outside the success radius); beside them the critic's Q
at the first step against the episode's outcome (a critic that rates failures as high as
successes cannot steer the actor to the grasp).
With ``--explore`` the episodes act as the trainer's rollouts do (the run's ``noise_eps`` and
``random_eps``): how often exploration lifts the object, i.e. whether hindsight relabelling
ever sees an achieved goal above the table. With ``--scripted`` the env's scripted pick-and-place
(:class:`dextgen_ctrl.scripted_env.EnvPickPolicy`) acts instead: the same figures for a policy
that grasps, to compare with.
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
    p.add_argument("--explore", action="store_true", help="act with the run's exploration noise")
    p.add_argument("--scripted", action="store_true", help="the env's scripted grasp acts instead of the policy")
    args = p.parse_args()
    torch.set_num_threads(1)
    pol = load_policy(args.run)
    env = pol.make_env()
    u = env.unwrapped
    ol = u.observation_layout
    n = args.episodes
    act = pol.act
    if args.explore:
        import yaml

        cfg = yaml.safe_load((args.run / "config.yaml").read_text())
        rng = np.random.default_rng(0)

        def act(obs):  # the rollout's noise, applied in the actor's [-1, 1] units
            a = (pol.act(obs) - pol.action_offset) / pol.action_scale
            a = pol._host.explore(a[None].astype(np.float32), cfg["noise_eps"], cfg["random_eps"], rng)[0]
            return a * pol.action_scale + pol.action_offset
    if args.scripted:
        from dextgen_ctrl.scripted_env import EnvPickPolicy

        act = EnvPickPolicy(env)
    critic = load_critic(args.run)
    a_hand = u.action_layout.get("hand")
    late_hand: dict[tuple[str, str], list[np.ndarray]] = {}  # the hand command of the last 10 steps
    restart = getattr(act, "reset", lambda: None)  # the scripted policy's state machine
    succ = trivial = lifted = moved = 0
    by_height: dict[str, list[float]] = {"low": [], "high": []}
    closest, angle = [], []
    classes: dict[str, dict[str, int]] = {"low": {}, "high": {}}
    q_first: dict[str, list[float]] = {"success": [], "failure": []}
    for ep in range(n):
        obs, _ = env.reset(seed=1000 + ep)
        restart()
        o0 = obs["observation"][ol["object_pos"]].copy()
        high = obs["desired_goal"][2] > o0[2] + u.distance_threshold
        near, top = 1.0, o0[2]
        q_first["pending"] = [_first_q(pol, critic, obs)] if critic is not None and not args.scripted else []
        hand_cmd = []
        for _ in range(50):
            a = act(obs)
            obs, _, _, _, info = env.step(a)
            if a_hand is not None:
                hand_cmd.append(np.asarray(a)[a_hand])
            o = obs["observation"]
            near = min(near, float(np.linalg.norm(o[ol["palm_pos"]] - o[ol["object_pos"]])))
            top = max(top, float(o[ol["object_pos"]][2]))
        rot = matrix_from_rot6d(o[ol["palm_rot6d"]])
        angle.append(np.degrees(np.arccos(np.clip((np.trace(rot.T @ u.home_rotation) - 1) / 2, -1, 1))))
        closest.append(near)
        succ += info["is_success"]
        by_height["high" if high else "low"].append(float(info["is_success"]))
        lifted += top > o0[2] + 0.03
        moved += np.linalg.norm(o[ol["object_pos"]] - o0) > 0.02
        kind = _outcome(bool(info["is_success"]), o0, o[ol["object_pos"]], top)
        bucket = classes["high" if high else "low"]
        bucket[kind] = bucket.get(kind, 0) + 1
        if hand_cmd:
            late_hand.setdefault(("success" if kind == "success" else "failure", "high" if high else "low"), []).append(
                np.mean(hand_cmd[-10:], axis=0))
        q_first["success" if info["is_success"] else "failure"] += q_first.pop("pending")
        obs, _ = env.reset(seed=1000 + ep)
        obs, _ = env.reset(seed=1000 + ep, options={"goal": obs["achieved_goal"].copy()})
        restart()
        for _ in range(50):
            obs, _, _, _, info = env.step(act(obs))
        trivial += info["is_success"]
    who = "scripted" if args.scripted else f"epoch {pol.epoch}" + (" (exploring)" if args.explore else "")
    print(f"{who}: success {succ / n:.2f}, on goals met at the start {trivial / n:.2f}, "
          f"lifted {lifted / n:.2f}, moved {moved / n:.2f}")
    print("success by goal height: " + ", ".join(
        f"{k} {np.mean(v):.2f} ({len(v)} goals)" if v else f"{k} - (0 goals)" for k, v in by_height.items()))
    print(f"closest palm-object distance, median {np.median(closest):.3f} m; palm from facing down at the end, "
          f"median {np.median(angle):.0f} deg")
    for k, v in classes.items():
        print(f"{k} goals by outcome: " + ", ".join(f"{c} {m}" for c, m in sorted(v.items())))
    for (who_, h), v in sorted(late_hand.items()):
        print(f"hand command, last 10 steps, {who_} on {h} goals ({len(v)}): mean per actuator "
              + np.array2string(np.mean(v, axis=0), precision=2) + ", lowest " + np.array2string(np.min(v, axis=0), precision=2))
    if q_first["success"] or q_first["failure"]:
        print("critic Q at the first step, mean: " + ", ".join(
            f"{k} {np.mean(v):.2f} ({len(v)})" for k, v in q_first.items() if v))
    ck_path = args.run / "checkpoint.pt"
    if ck_path.is_file():
        ck = torch.load(ck_path, map_location="cpu", weights_only=False)
        print("last epochs (epoch, success, mean Q, critic loss):",
              [(r["epoch"], r["success_rate"], round(r["mean_q"], 2), round(r["critic_loss"], 4)) for r in ck["metrics"][-3:]])
    return 0


def _outcome(success: bool, start: np.ndarray, end: np.ndarray, top: float) -> str:
    """What the object did in one episode: success, or the way it failed."""
    if success:
        return "success"
    if np.linalg.norm(end - start) <= 0.02 and top <= start[2] + 0.03:
        return "untouched"
    if top <= start[2] + 0.03:
        return "pushed"
    return "dropped" if end[2] < start[2] + 0.01 else "held_off_goal"


def load_critic(run: Path):
    """The critic of ``RUN/checkpoint.pt`` (``None`` when the run folder has none: the committed
    folders keep only the policy)."""
    from policies.networks import Critic

    path = run / "checkpoint.pt"
    if not path.is_file():
        return None
    sd = torch.load(path, map_location="cpu", weights_only=False)["agent"]["critic"]
    weights = [v for k, v in sd.items() if k.endswith("weight")]
    # the first layer takes observation, goal and action together: only their sum matters here
    critic = Critic(weights[0].shape[1], 0, [w.shape[0] for w in weights[:-1]])
    critic.load_state_dict(sd)
    return critic.eval()


def _first_q(pol, critic, obs: dict) -> float:
    """The critic's Q of the greedy action at ``obs`` (the discounted return it expects)."""
    if critic is None:
        return float("nan")
    o = torch.as_tensor(obs["observation"][None], dtype=torch.float32)
    g = torch.as_tensor(obs["desired_goal"][None], dtype=torch.float32)
    x = torch.cat((pol.o_norm.normalize_torch(o), pol.g_norm.normalize_torch(g)), dim=-1)
    a = (pol.act(obs)[None] - pol.action_offset) / pol.action_scale
    with torch.no_grad():
        return float(critic(x, torch.as_tensor(a, dtype=torch.float32)).reshape(-1)[0])


if __name__ == "__main__":
    sys.exit(main())
