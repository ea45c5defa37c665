"""The ``dextgen`` command line.

Subcommands: ``scene``, ``scripted``, ``demos``, ``train``, ``eval``, ``render``, ``view``, ``plot``, ``bench``.
Every command that measures prints one JSON object with ``--json``. ``train``, ``eval``,
``plot`` and ``experiment`` are the trainer's (package ``policies``) and get the rest of the
command line as it is: ``dextgen train --help`` shows their options. ``bench`` runs the
:mod:`benchmarks` package (apart from the library); ``bench update``, ``bench allreduce``,
``bench checkpoint`` and ``bench train`` get the rest of the command line as ``train`` does;
so does ``view`` (the browser viewer, :mod:`dextgen.view_cli`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Sequence

import dextgen_ctrl  # noqa: F401  (registers the DextGen/... envs, chooses MUJOCO_GL before mujoco is imported)
from policies.jsonout import dumps as finite_json  # (no NaN in printed JSON)
from dextgen_common.flags import json_dict

from .output import print_result

__all__ = ["main", "scene_summary", "record_demos"]

_FORWARDED = {"train": "train_main", "eval": "eval_main", "plot": "plot_main", "experiment": "experiment_main"}
_FORWARDED_BENCH = ("update", "allreduce", "train", "checkpoint")  # dextgen bench <name>: they parse their own options


# --------------------------------------------------------------------------- demos


def record_demos(env_id: str, env_kwargs: dict, episodes: int, seed: int, out: Path,
                 keep_failures: bool = False, progress: bool = False) -> dict[str, Any]:
    """Episodes of the env's scripted policy through ``gymnasium.make(env_id)``, written as a
    demonstration file (:mod:`policies.demos`); returns what was kept."""
    import gymnasium as gym
    import numpy as np

    from dextgen_ctrl.scripted_env import make_env_policy
    from policies.demos import Demos, normalise_actions, save_demos

    env = gym.make(env_id, **env_kwargs)
    act = make_env_policy(env)
    T = int(env.spec.max_episode_steps)
    low, high = env.action_space.low, env.action_space.high
    keep: dict[str, list] = {k: [] for k in ("obs", "ag", "g", "actions", "lengths")}
    successes = 0
    bar = _bar(episodes, "demos") if progress else None
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        getattr(act, "reset", lambda: None)()
        o = np.zeros((T + 1, obs["observation"].size), np.float32)
        ag = np.zeros((T + 1, obs["achieved_goal"].size), np.float32)
        g = np.zeros((T, obs["desired_goal"].size), np.float32)
        a = np.zeros((T, env.action_space.shape[0]), np.float32)
        o[0], ag[0] = obs["observation"], obs["achieved_goal"]
        info: dict = {}
        t = 0
        for t in range(T):
            g[t] = obs["desired_goal"]
            action = np.asarray(act(obs), np.float64)
            a[t] = normalise_actions(action, low, high)
            obs, _, term, trunc, info = env.step(action)
            o[t + 1], ag[t + 1] = obs["observation"], obs["achieved_goal"]
            if term or (trunc and t + 1 < T):
                break
        ok = bool(info.get("is_success", 0.0))
        successes += ok
        if ok or keep_failures:
            for k, v in (("obs", o), ("ag", ag), ("g", g), ("actions", a), ("lengths", t + 1)):
                keep[k].append(v)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    env.close()
    if not keep["obs"]:
        raise ValueError(f"demos: no episode of the scripted policy on {env_id} succeeded; nothing written")
    demos = Demos(*(np.stack(keep[k]) for k in ("obs", "ag", "g", "actions")), np.asarray(keep["lengths"], np.int64),
                  env_id)
    save_demos(out, demos)
    return {"env_id": env_id, "env_kwargs": env_kwargs, "episodes": episodes, "seed": seed,
            "success_rate": successes / episodes, "kept": demos.n, "out": str(out)}


def _bar(total: int, desc: str):
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit="episode", file=sys.stderr)


# --------------------------------------------------------------------------- scene


def scene_summary(hand: str, obj: str | None) -> dict[str, Any]:
    """nq, nv, nu, joint and actuator names, masses, palm pose at the home keyframe."""
    import mujoco
    import numpy as np

    from dextgen_ctrl import scene
    from dextgen_ctrl.rotations import matrix_to_quat

    model = scene.load_scene(hand, obj)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    names = lambda objtype, n: [mujoco.mj_id2name(model, objtype, i) for i in range(n)]  # noqa: E731
    hand_root = model.body(scene.HAND_PREFIX + scene.hand_info(hand).root_body).id
    masses = {
        "arm": float(model.body("panda_link0").subtreemass[0] - model.body_subtreemass[hand_root]),
        "hand": float(model.body_subtreemass[hand_root]),
    }
    if obj is not None:
        masses["object"] = float(model.body("object").subtreemass[0])
    masses["total"] = float(model.body_subtreemass[0])
    palm = data.site("palm")
    return {
        "hand": hand,
        "object": obj,
        "nq": int(model.nq),
        "nv": int(model.nv),
        "nu": int(model.nu),
        "joints": names(mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        "actuators": names(mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        "masses_kg": masses,
        "palm_home": {
            "position": np.round(palm.xpos, 6).tolist(),
            "quat_wxyz": np.round(matrix_to_quat(palm.xmat.reshape(3, 3)), 6).tolist(),
        },
        "timestep": float(model.opt.timestep),
    }


def render_scene_image(hand: str, obj: str | None, out: Path, camera: str = "front",
                       width: int = 960, height: int = 720) -> Path:
    """One offscreen picture of the scene at its home keyframe."""
    import mujoco

    from dextgen_ctrl import scene
    from dextgen_ctrl.video import make_renderer, write_image

    model = scene.load_scene(hand, obj)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    renderer = make_renderer(model, height, width)
    renderer.update_scene(data, camera=camera)
    write_image(out, renderer.render())
    renderer.close()
    return out


# --------------------------------------------------------------------------- parser


def _parser() -> argparse.ArgumentParser:
    from dextgen_ctrl.scene import HANDS, OBJECTS

    p = argparse.ArgumentParser(
        prog="dextgen",
        description="DextGen: Panda + parallel-jaw / Barrett / Shadow hands learning to grasp from sparse "
                    "rewards (DDPG + HER). Every command that measures prints one JSON object with --json; "
                    "`dextgen COMMAND --help` shows a command's options.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("scene", help="describe a scene (and render one picture)")
    s.add_argument("--hand", required=True, choices=list(HANDS))
    s.add_argument("--object", choices=list(OBJECTS), default=None)
    s.add_argument("--image", type=Path, default=None, help="write an offscreen PNG of the home pose")
    s.add_argument("--camera", default="front", help="camera name (front, side, close)")
    s.add_argument("--json", action="store_true", help="print one JSON object")

    s = sub.add_parser("scripted", help="run the scripted pick-and-place and report its success rate",
                       description="Scripted pick-and-place. With --env: through the registered env's reset "
                                   "and step only (50 steps, actions in [-1, 1], reading the observation), "
                                   "as a policy would: proves the task is solvable within its episode. "
                                   "With --hand/--object: on the controller directly (--max-steps periods).")
    s.add_argument("--env", default=None, help="Gymnasium id, e.g. DextGen/ParallelJawCube-v2")
    s.add_argument("--env-kwargs", default="{}", help="with --env: JSON dict for gymnasium.make")
    s.add_argument("--hand", choices=list(HANDS), help="without --env: the hand")
    s.add_argument("--object", choices=list(OBJECTS), help="without --env: the object")
    s.add_argument("--episodes", type=int, default=100)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--max-steps", type=int, default=150, help="without --env: control steps per episode (0.04 s each)")
    s.add_argument("--video", type=Path, default=None, help="without --env: record the episodes to this mp4 "
                                                            "(with --env use `dextgen render --env ID --scripted`)")
    s.add_argument("--json", action="store_true")

    s = sub.add_parser("demos", help="record the env's scripted grasp as a demonstration file for `train`",
                       description="Record episodes of the env's scripted grasp through its own reset and step "
                                   "(dextgen_ctrl.scripted_env), in the trainer's arrays and the actor's "
                                   "normalised action units, as an .npz for the config field `demos` "
                                   "(behaviour cloning behind a Q-filter; docs/usage.md). Only successful "
                                   "episodes are kept, unless --keep-failures.")
    s.add_argument("--env", required=True, help="Gymnasium id, e.g. DextGen/BarrettSphere-v2")
    s.add_argument("--env-kwargs", default="{}", help="JSON dict for gymnasium.make")
    s.add_argument("--episodes", type=int, default=100, help="episodes to run (default 100)")
    s.add_argument("--seed", type=int, default=0, help="seed of the first episode (then +1 each)")
    s.add_argument("--out", type=Path, required=True, help="the .npz to write (refused if it exists, without --force)")
    s.add_argument("--force", action="store_true", help="overwrite --out")
    s.add_argument("--keep-failures", action="store_true", help="keep the episodes that miss the goal too")
    s.add_argument("--json", action="store_true")

    for name, help_ in (("train", "train DDPG+HER (see `dextgen train --help`)"),
                        ("eval", "evaluate a trained policy (see `dextgen eval --help`)"),
                        ("plot", "plot success curves of runs (see `dextgen plot --help`)"),
                        ("experiment", "run one of the paper's experiments (see `dextgen experiment --help`)")):
        sub.add_parser(name, help=help_, add_help=False)

    s = sub.add_parser("render", help="record a video of an environment (scripted or a trained policy)")
    s.add_argument("--env", default=None, help="Gymnasium id, e.g. DextGen/ParallelJawCube-v2 "
                                               "(default: the checkpoint's env)")
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--scripted", action="store_true", help="drive the env with the scripted policy")
    g.add_argument("--checkpoint", type=Path, help="run directory with policy.pt")
    s.add_argument("--out", type=Path, required=True, help="output .mp4")
    s.add_argument("--episodes", type=int, default=2)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--camera", default="front")
    s.add_argument("--env-kwargs", default="{}", help="JSON dict of keyword arguments for gymnasium.make")

    sub.add_parser("view", help="play an episode in the browser: a policy, the scripted grasp or a recorded "
                                "file (see `dextgen view --help`)", add_help=False)

    s = sub.add_parser("bench", help="benchmarks: physics, ik, env, update, allreduce, checkpoint, train")
    bsub = s.add_subparsers(dest="bench", required=True, metavar="WHAT")
    b = bsub.add_parser("physics", help="mj_step per second of a scene")
    b.add_argument("--hand", required=True, choices=list(HANDS))
    b.add_argument("--object", choices=list(OBJECTS), default=None)
    b.add_argument("--steps", type=int, default=20000)
    b.add_argument("--json", action="store_true")
    b = bsub.add_parser("ik", help="palm-pose controller speed and accuracy (with physics)")
    b.add_argument("--hand", required=True, choices=list(HANDS))
    b.add_argument("--targets", type=int, default=200)
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--backend", choices=("mink", "pink"), default="mink",
                   help="mink: the MuJoCo controller (default); pink: the Pinocchio/Pink one on the same scene")
    b.add_argument("--json", action="store_true")
    b = bsub.add_parser("env", help="environment step rate and overhead over the physics (means without the steps the VM stalled in)")
    b.add_argument("--env", required=True)
    b.add_argument("--steps", type=int, default=5000)
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--json", action="store_true")
    bsub.add_parser("update", help="one DDPG optimisation step (see `dextgen bench update --help`)",
                    add_help=False)
    bsub.add_parser("allreduce", help="the multi-worker gradient all_reduce (see `dextgen bench allreduce --help`)",
                    add_help=False)
    bsub.add_parser("checkpoint", help="a worker's checkpoint of a full replay buffer: the epoch's episodes "
                                       "against the whole buffer (see `dextgen bench checkpoint --help`)",
                    add_help=False)
    bsub.add_parser("train", help="a timed real training run: env steps/s and where the time goes, fast path "
                                  "and fp32 (see `dextgen bench train --help`)", add_help=False)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) >= 2 and argv[0] == "bench" and argv[1] in _FORWARDED_BENCH:
        return int(_forwarded_bench(argv[1])(argv[2:]) or 0)
    if argv and argv[0] == "view":
        from .view_cli import main as view_main

        return int(view_main(argv[1:]) or 0)
    forwarded = (_FORWARDED.get(argv[0]), argv[1:]) if argv else (None, argv)
    if forwarded[0] is not None:
        from policies import cli as pcli

        return int(getattr(pcli, forwarded[0])(forwarded[1]) or 0)
    args = _parser().parse_args(argv)
    import gymnasium

    try:
        return _dispatch(args)
    except (ValueError, OSError, RuntimeError, TypeError, gymnasium.error.Error) as e:
        # (TypeError, gymnasium's errors: what gymnasium.make raises for a bad id or keyword)
        print(f"dextgen {args.command}: error: {e}", file=sys.stderr)
        return 2


def _forwarded_bench(name: str):
    """The ``main(argv)`` of ``dextgen bench <name>`` for a benchmark that parses its own options."""
    if name == "update":
        from benchmarks.update import main
    elif name == "allreduce":
        from benchmarks.allreduce import main
    elif name == "train":
        from benchmarks.train import main
    elif name == "checkpoint":
        from benchmarks.checkpoint import main
    else:
        raise AssertionError(name)
    return main


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "scene":
        result = scene_summary(args.hand, args.object)
        if args.image is not None:
            result["image"] = str(render_scene_image(args.hand, args.object, args.image, args.camera))
        if args.json:
            print(finite_json(result))
        else:
            for k in ("hand", "object", "nq", "nv", "nu", "masses_kg", "palm_home", "image"):
                if k in result:
                    print(f"{k}: {result[k]}")
            print(f"joints ({len(result['joints'])}): {' '.join(result['joints'])}")
            print(f"actuators ({len(result['actuators'])}): {' '.join(result['actuators'])}")
        return 0
    if args.command == "scripted":
        if args.env is not None:
            if args.hand or args.object or args.video:
                raise ValueError("--env drives a registered env: leave out --hand, --object and --video")
            from dextgen_ctrl.envs import check_env_request
            from dextgen_ctrl.scripted_env import evaluate_env_scripted

            kwargs = json_dict(args.env_kwargs, "--env-kwargs")
            check_env_request(args.env, kwargs)
            result = evaluate_env_scripted(args.env, args.episodes, args.seed, kwargs, progress=not args.json)
            print_result(result, args.json)
            return 0
        if args.hand is None or args.object is None:
            raise ValueError("give --env ID, or both --hand and --object")
        from dextgen_ctrl.scripted import evaluate_scripted

        result = evaluate_scripted(args.hand, args.object, args.episodes, args.seed, video=args.video,
                                   max_steps=args.max_steps, progress=not args.json)
        print_result(result, args.json)
        return 0
    if args.command == "demos":
        from dextgen_ctrl.envs import check_env_request

        kwargs = json_dict(args.env_kwargs, "--env-kwargs")
        check_env_request(args.env, kwargs)
        if args.episodes < 1:
            raise ValueError(f"--episodes: expected an integer >= 1, got {args.episodes}")
        if args.out.exists() and not args.force:
            raise ValueError(f"--out {args.out}: exists; pass --force to overwrite it")
        print_result(record_demos(args.env, kwargs, args.episodes, args.seed, args.out, args.keep_failures,
                            progress=not args.json), args.json)
        return 0
    if args.command == "render":
        from dextgen_ctrl.envs import check_env_request
        from dextgen_ctrl.render import render_episodes

        kwargs = json_dict(args.env_kwargs, "--env-kwargs")
        policy = None
        env_id = args.env
        if args.checkpoint is not None:
            from policies.evaluate import load_policy

            loaded = load_policy(args.checkpoint)
            policy = loaded.act
            env_id = env_id or loaded.env_id
            kwargs = {**getattr(loaded, "env_kwargs", {}), **kwargs}
        if env_id is None:
            raise ValueError("--env is required with --scripted")
        check_env_request(env_id, kwargs)
        out = render_episodes(env_id, args.out, scripted=args.scripted, policy=policy, episodes=args.episodes,
                              seed=args.seed, camera=args.camera, env_kwargs=kwargs)
        print(f"wrote {out}")
        return 0
    if args.command == "bench":
        if args.bench == "physics":
            from benchmarks.physics import bench_physics

            print_result(bench_physics(args.hand, args.object, args.steps), args.json)
        elif args.bench == "ik":
            from benchmarks.ik import bench_ik

            print_result(bench_ik(args.hand, n_targets=args.targets, seed=args.seed, backend=args.backend), args.json)
        elif args.bench == "env":
            from dextgen_ctrl.envs import check_env_request
            from benchmarks.env import bench_env

            check_env_request(args.env)
            print_result(bench_env(args.env, steps=args.steps, seed=args.seed), args.json)
        return 0
    raise AssertionError(args.command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
