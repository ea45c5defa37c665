"""Scripted pick-and-place with the palm-pose controller (no learning).

    python examples/scripted_grasp.py --hand parallel_jaw --object cube --episodes 10 --video pick.mp4

Builds the scene, the :class:`~dextgen_ctrl.controller.PalmPoseController` and the
:class:`~dextgen_ctrl.hand_maps.HandCommandMap` explicitly, from the public API (``dextgen_ctrl``),
runs one episode step by step (printing the state machine's phases), then evaluates a few seeded
episodes.
"""

from __future__ import annotations

import argparse
import json

# dextgen_ctrl first: importing it sets MUJOCO_GL (offscreen rendering) before mujoco is imported
from dextgen_ctrl import (GOAL_TOLERANCE, HandCommandMap, PalmPoseController, PickAndPlace, evaluate_scripted,
                          grasp_spec, load_scene, object_info, place_object, sample_episode)

import mujoco
import numpy as np


def one_episode(hand: str, obj: str, seed: int) -> None:
    model = load_scene(hand, obj)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    episode = sample_episode(np.random.default_rng(seed), object_info(obj, hand).half_height)
    place_object(model, data, episode)
    mujoco.mj_forward(model, data)

    controller = PalmPoseController(model, data, hand)  # mink differential IK on the arm
    machine = PickAndPlace(controller, HandCommandMap(model), grasp_spec(hand, obj), episode.goal)
    phase = None
    for step in range(150):
        machine.act()  # palm target + hand command, controller.step()
        mujoco.mj_step(model, data, nstep=20)  # one control period = 0.04 s
        if machine.phase != phase:
            phase = machine.phase
            print(f"step {step:3d}: {phase:9s} palm {np.round(data.site('palm').xpos, 3)}")
        if machine.done:
            break
    dist = np.linalg.norm(data.body("object").xpos - episode.goal)
    print(f"object {dist * 100:.1f} cm from the goal ({'success' if dist < GOAL_TOLERANCE else 'failure'})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hand", default="parallel_jaw", choices=["parallel_jaw", "barrett", "shadow"])
    ap.add_argument("--object", default="cube", choices=["cube", "sphere", "cylinder", "mesh"])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--video", default=None, help="record the first episodes to this .mp4")
    args = ap.parse_args()
    one_episode(args.hand, args.object, args.seed)
    stats = evaluate_scripted(args.hand, args.object, args.episodes, args.seed, video=args.video)
    print(json.dumps(stats, indent=2))


if __name__ == "__main__":
    main()
