"""``dextgen view``: an episode in the browser (viser), from a policy, the scripted grasp or a file.

What it plays comes from one of three sources: ``--policy RUN`` (a run folder with
``policy.pt``: one greedy episode on the env it trained on), ``--scripted --env ID`` (the env's
scripted grasp, as ``dextgen scripted --env``) or ``--episode FILE`` (a file written earlier
with ``--record``; it replays without the policy and without a simulator step). Then:

* by default it serves the page (``--host``, ``--port``) until Ctrl-C (or ``--seconds``);
* ``--screenshot PNG`` instead opens the page in headless Chromium, waits for its canvas,
  writes the screenshot and prints what the page and the server reported, then exits;
* ``--record FILE`` writes the episode (:mod:`dextgen_ctrl.episode`); with ``--no-serve`` that
  is all it does.

It joins ``policies`` (the policy) and ``dextgen_ctrl`` (the env, the episode, the viewer), so
it lives with the command line, above both.
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path
from typing import Any, Sequence

__all__ = ["build_parser", "main", "episode_from_args", "HIDE_SOFTWARE_GL_NOTICE"]

#: JavaScript that hides viser's "Software WebGL rendering detected" notice before a screenshot
#: (headless Chromium always renders in software; the notice would cover the scene)
HIDE_SOFTWARE_GL_NOTICE = """(() => { let n = 0;
  document.querySelectorAll('[class*="Notification-root"]').forEach(e => {
    if (e.innerText.includes('Software WebGL')) { e.style.display = 'none'; n++; } });
  return n; })()"""


def build_parser(prog: str = "dextgen view") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description="Play one episode in the browser (viser): the bodies, the goal (green sphere of the\n"
                    "success radius), the palm target (orange, joined to the palm) and the contacts (red,\n"
                    "with their normals); a timeline slider that scrubs, play/pause and speed; the camera\n"
                    "is free. The episode comes from a trained policy, the scripted grasp or a file\n"
                    "written earlier with --record (that replays without the policy or a simulator step).",
        epilog="examples:\n"
               "  dextgen view --policy docs/results/parallel_jaw_cube_s0\n"
               "  dextgen view --scripted --env DextGen/ParallelJawCube-v2 --record scripted.npz --no-serve\n"
               "  dextgen view --episode scripted.npz --port 8081\n"
               "  dextgen view --policy docs/results/parallel_jaw_cube_s0 --seed 4 --frame -1 --pause "
               "--screenshot cube.png\n"
               "From another machine: ssh -L 8080:localhost:8080 HOST, then open http://localhost:8080/.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_argument_group("what to play (exactly one)")
    g = src.add_mutually_exclusive_group(required=True)
    g.add_argument("--policy", type=Path, metavar="RUN", help="a run folder with policy.pt (or the policy.pt): "
                                                               "one greedy episode on the env it trained on")
    g.add_argument("--scripted", action="store_true", help="the env's scripted grasp (needs --env)")
    g.add_argument("--episode", type=Path, metavar="FILE", help="an episode file written by --record")
    src.add_argument("--env", default=None, metavar="ID", help="with --scripted: the Gymnasium id, e.g. "
                                                               "DextGen/ParallelJawCube-v2 (a policy plays its own env)")
    src.add_argument("--env-kwargs", default="{}", metavar="JSON",
                     help="JSON object of keyword arguments for gymnasium.make (with --policy or --scripted)")
    src.add_argument("--seed", type=int, default=0, help="the episode's reset seed (default 0)")
    src.add_argument("--max-steps", type=int, default=None, metavar="N",
                     help="cut the episode after N steps (default: the env's time limit)")
    out = p.add_argument_group("what to do with it")
    out.add_argument("--record", type=Path, default=None, metavar="FILE",
                     help="write the episode to FILE (.npz) to replay later with --episode")
    out.add_argument("--force", action="store_true", help="overwrite an existing --record file")
    out.add_argument("--no-serve", action="store_true", help="with --record: write the file and exit")
    out.add_argument("--screenshot", type=Path, default=None, metavar="PNG",
                     help="load the page in headless Chromium, write its screenshot to PNG, report and exit")
    out.add_argument("--json", action="store_true", help="with --screenshot or --no-serve: print one JSON object")
    view = p.add_argument_group("the viewer")
    view.add_argument("--host", default="127.0.0.1",
                      help="address to listen on (default 127.0.0.1; 0.0.0.0 for other machines)")
    view.add_argument("--port", type=int, default=None,
                      help="port (default 8080; with --screenshot a free one)")
    view.add_argument("--camera", default=None, help="the scene camera the view starts from: front, side, close "
                                                     "(default front; a scene without one: a view of the whole model); then it is free")
    view.add_argument("--frame", type=int, default=0, help="the frame shown first (negative: from the end, "
                                                           "-1 the last); default 0")
    view.add_argument("--pause", action="store_true", help="start paused at --frame (default: play, looping)")
    view.add_argument("--seconds", type=float, default=None,
                      help="serve this long, then exit (default: until Ctrl-C); with --screenshot, how long "
                           "to play before the picture (default 2)")
    view.add_argument("--width", type=int, default=1280, help="--screenshot width in pixels (default 1280)")
    view.add_argument("--height", type=int, default=800, help="--screenshot height in pixels (default 800)")
    return p


def _check_args(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.scripted and args.env is None:
        p.error("--scripted needs --env ID (e.g. DextGen/ParallelJawCube-v2)")
    if args.policy is not None and args.env is not None:
        p.error("--policy plays the env it trained on: leave out --env (--env-kwargs can change its keywords)")
    if args.episode is not None:
        given = [f for f, v in (("--env", args.env), ("--max-steps", args.max_steps)) if v is not None]
        if args.env_kwargs != "{}":
            given.append("--env-kwargs")
        if given:
            p.error(f"--episode replays a recorded episode: leave out {', '.join(given)}")
    if args.no_serve and args.record is None:
        p.error("--no-serve only makes sense with --record FILE")
    if args.no_serve and args.screenshot is not None:
        p.error("--no-serve and --screenshot: pick one")
    if args.json and not (args.no_serve or args.screenshot is not None):
        p.error("--json prints the result of --screenshot or --no-serve; serving prints its URL")
    if args.record is not None and args.record.exists() and not args.force:
        p.error(f"--record {args.record}: exists; pass --force to overwrite it")
    if args.max_steps is not None and args.max_steps < 1:
        p.error(f"--max-steps: expected an integer >= 1, got {args.max_steps}")
    if args.seconds is not None and not args.seconds > 0:
        p.error(f"--seconds: expected a number > 0, got {args.seconds}")
    if args.port is not None and not 0 <= args.port <= 65535:
        p.error(f"--port: expected 0..65535, got {args.port}")
    if min(args.width, args.height) < 64:
        p.error(f"--width/--height: expected at least 64 pixels, got {args.width}x{args.height}")


def episode_from_args(args: argparse.Namespace):
    """The :class:`~dextgen_ctrl.episode.Episode` the arguments name: read from ``--episode``,
    or recorded now from ``--policy`` or ``--scripted``."""
    from dextgen_ctrl.episode import load_episode, record_episode

    if args.episode is not None:
        return load_episode(args.episode)
    from dextgen_common.flags import json_dict

    kwargs = json_dict(args.env_kwargs, "--env-kwargs")
    if args.policy is not None:
        from policies.evaluate import load_policy

        policy = load_policy(args.policy)
        env = policy.make_env(**kwargs)  # (its env, sizes checked, the curriculum's final threshold)
        act, source = policy.act, f"policy {args.policy}"
        env_id, env_kwargs = policy.env_id, {**policy.env_kwargs, **kwargs}
        max_steps = args.max_steps or policy.episode_length or None
    else:
        from dextgen_ctrl.envs import check_env_request
        from dextgen_ctrl.render import _scripted_policy

        check_env_request(args.env, kwargs)
        env = _make(args.env, kwargs)
        act, source, max_steps = _scripted_policy(env), "scripted", args.max_steps
        env_id, env_kwargs = args.env, kwargs
    try:
        return record_episode(env, act, seed=args.seed, env_id=env_id, env_kwargs=env_kwargs, source=source,
                              max_steps=max_steps)
    finally:
        env.close()


def _make(env_id: str, kwargs: dict):
    import gymnasium as gym

    import dextgen_ctrl  # noqa: F401  (registers the ids)

    try:
        return gym.make(env_id, **kwargs)
    except gym.error.Error as e:
        raise ValueError(f"--env {env_id!r}: {e}") from None


def _serve(viewer, seconds: float | None) -> None:
    print(f"serving {viewer.episode.env_id} ({viewer.episode.source or 'episode'}, {viewer.n_frames} frames) "
          f"at {viewer.url}  (Ctrl-C to stop)", flush=True)
    try:
        viewer.run(max_seconds=seconds)
    except KeyboardInterrupt:
        pass


def _screenshot(viewer, args: argparse.Namespace) -> dict[str, Any]:
    """Play (or hold the paused frame) while headless Chromium loads the page; the picture is
    taken once the server saw the page's camera (its 3D view is up) and a frame reached it."""
    from dextgen_ctrl.browser import screenshot_page

    stop = threading.Event()
    player = threading.Thread(target=viewer.run, args=(stop,), daemon=True)
    player.start()

    def ready() -> bool:
        st = viewer.stats
        return st.canvases > 0 and (args.pause or st.frames_shown > st.frames_shown_at_connect)

    try:
        page = screenshot_page(viewer.url, args.screenshot, width=args.width, height=args.height, ready=ready,
                               settle=2.0 if args.seconds is None else args.seconds,
                               script=HIDE_SOFTWARE_GL_NOTICE)
    finally:
        stop.set()
        player.join(timeout=10)
    rep = viewer.report()
    rep.update(screenshot=str(page.png), page_title=page.title, page_canvas=page.canvas,
               page_shows_title=viewer.title in page.text, page_load_s=round(page.load_seconds, 2),
               chromium_s=round(page.seconds, 2))
    return rep


def main(argv: Sequence[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    _check_args(p, args)
    from policies.jsonout import dumps

    try:
        ep = episode_from_args(args)
        result: dict[str, Any] = {"env_id": ep.env_id, "source": ep.source, "seed": ep.seed,
                                  "frames": ep.n_frames, "success": bool(ep.is_success[-1])}
        if args.record is not None:
            from dextgen_ctrl.episode import save_episode

            result["record"] = str(save_episode(args.record, ep))
            if not args.json:
                print(f"wrote {args.record} ({ep.n_frames} frames of {ep.env_id})")
        if args.no_serve:
            if args.json:
                print(dumps(result))
            return 0
        try:
            from dextgen_ctrl.viewer import EpisodeViewer
            import viser  # noqa: F401
        except ImportError as e:
            raise RuntimeError(f"the browser viewer needs viser ({e}): pip install 'viser>=1.1,<2'") from None
        from dextgen_ctrl.episode import episode_model

        model = episode_model(ep, f"episode file {args.episode}" if args.episode else "episode")
        port = args.port if args.port is not None else (0 if args.screenshot else 8080)
        viewer = EpisodeViewer(model, ep, host=args.host, port=port, camera=args.camera, frame=args.frame,
                               play=not args.pause)
        try:
            if args.screenshot is not None:
                result.update(_screenshot(viewer, args))
                if args.json:
                    print(dumps(result))
                else:
                    for k in ("screenshot", "env_id", "frames", "frame", "geoms_shown", "canvases",
                              "frames_shown_since_connect", "page_shows_title", "page_load_s"):
                        print(f"{k}: {result[k]}")
                    print(f"bodies ({len(result['bodies'])}): {' '.join(result['bodies'])}")
            else:
                _serve(viewer, args.seconds)
        finally:
            viewer.close()
        return 0
    except (ValueError, OSError, RuntimeError) as e:
        print(f"dextgen view: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
