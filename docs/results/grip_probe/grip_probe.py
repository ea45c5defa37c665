"""Does the BarrettHand policy lose the sphere because it closes its fingers too weakly?

Runs a trained policy greedily, as ``dextgen eval`` does, with its finger commands (the hand
actuators after the first, the spread) changed at the env's door: ``as_is``; scaled by a gain
and clipped (``gain2``, ``gain4``); or saturated to +1 wherever the policy closes them at all
(``closed_when_closing``: command > 0). Same seeds for every variant; prints one JSON line each.
If the held-and-lost episodes turn into successes with stronger commands, the policy's grip
command (not the hand, not the approach) is what fails.

    python docs/results/grip_probe/grip_probe.py docs/results/experiments/exploration_reduced/grasped_start_demos_bc_s0 --episodes 200
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

from policies.evaluate import evaluate, load_policy  # noqa: E402


def _variant(policy, fingers: slice, kind: str):
    act = policy.act

    def changed(obs):
        a = np.array(act(obs), dtype=np.float32)
        f = a[fingers]
        if kind.startswith("gain"):
            a[fingers] = np.clip(f * float(kind[4:]), -1.0, 1.0)
        elif kind == "closed_when_closing":
            a[fingers] = np.where(f > 0, 1.0, f)
        return a

    return changed


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("policy")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    policy = load_policy(args.policy)
    env = policy.make_env()
    hand = env.unwrapped.action_layout["hand"]
    env.close()
    fingers = slice(hand.start + 1, hand.stop)  # the spread (first hand actuator) as it is
    plain = policy.act
    for kind in ("as_is", "gain2", "gain4", "closed_when_closing"):
        policy.act = plain if kind == "as_is" else _variant(policy, fingers, kind)
        res = evaluate(policy, args.episodes, args.seed)
        keep = ("success_rate", "success_high", "success_low", "high_goals", "lift_rate")
        print(json.dumps({"variant": kind, **{k: res[k] for k in keep}}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
