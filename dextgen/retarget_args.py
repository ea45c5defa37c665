"""The arguments of ``dextgen-retarget``: its parser and what the flags mean as solver options.

:func:`build_parser` makes the parser of every subcommand (each argument type names what it
expected in its error); :func:`ik_options` and :func:`sequence_options` turn the parsed flags
into the options of :mod:`retargeting.ik` and :mod:`retargeting.sequence`, refusing flags that
do not go together. The runs themselves are :mod:`dextgen.retarget_cli`'s.
"""

from __future__ import annotations

import argparse
import math

from retargeting.hand_source import hand_names

__all__ = ["SEQUENCE_MAX_STEP", "build_parser", "ik_options", "sequence_options"]

#: ``--sequence``'s joint speed limit (rad per frame) where ``--max-step-rad`` is not given: under
#: the 0.3 rad jump bound that the penalty alone misses by a little on some motions
#: (docs/results/retarget_sequence.md)
SEQUENCE_MAX_STEP = 0.25


def _count(minimum: int):
    """An argparse type: an integer >= ``minimum`` (the error names what was given)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {v}")
        return v
    return parse


def _number(what: str, ok, finite_what: str):
    """An argparse type: a finite number for which ``ok(v)`` holds; ``what`` and ``finite_what``
    name it in the error of an unreadable and of an out-of-range value."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not math.isfinite(v) or not ok(v):
            raise argparse.ArgumentTypeError(f"expected {finite_what}, got {text}")
        return v
    return parse


_positive_mm = _number("a distance in mm > 0", lambda v: v > 0, "a finite distance in mm > 0")
_weight = _number("a weight >= 0", lambda v: v >= 0, "a finite weight >= 0")
_positive_rad = _number("an angle in rad > 0", lambda v: v > 0, "a finite angle in rad > 0")
_alpha = _number("a number in (0, 1]", lambda v: 0 < v <= 1, "a number in (0, 1] (1 = no filter)")


def build_parser(description: str) -> argparse.ArgumentParser:
    """The parser of ``dextgen-retarget`` and its subcommands (``description``: the top line of its help)."""
    p = argparse.ArgumentParser(
        prog="dextgen-retarget", description=description,
        epilog="Exit status: 0 done; 2 an input or write error (one line naming what was wrong); 128 + the "
        "signal's number when SIGINT, SIGTERM or SIGHUP stopped the run: --out is then as it was, as "
        "the run writes into a temporary folder beside it and moves its files in only at its end (a signal "
        "during that move waits for it; the message says whether the outputs were written).")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp: argparse.ArgumentParser, out_required: bool = True) -> None:
        sp.add_argument("--hand", default=None, choices=hand_names(), help="a built-in hand (default shadow)")
        sp.add_argument("--out", required=out_required,
                        help="output folder (new or existing; other files in it are kept)")
        sp.add_argument("--force", action="store_true",
                        help="overwrite this tool's outputs (eigengrasps.json, ...) where --out has them")
        sp.add_argument("--json", action="store_true", help="print one JSON summary")
        sp.add_argument("--seed", type=int, default=0)

    def ik(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--hand-model", metavar="FILE", help="a hand given by files: its model (MJCF .xml or URDF "
                        ".urdf), with --correspondence; instead of --hand")
        sp.add_argument("--correspondence", metavar="FILE",
                        help="the YAML correspondence of --hand-model: human keypoint -> robot frame, weight, chains, "
                        "palm site (see robots/<hand>/retarget.yaml)")
        sp.add_argument("--jobs", type=_count(1), default=1, help="worker processes")
        sp.add_argument("--threshold-mm", type=_positive_mm, default=20.0, help="reject grasps whose weighted RMS residual is above this")
        sp.add_argument("--free-wrist", action="store_true", help="let the IK rotate the targets about the wrist")
        sp.add_argument("--starts", type=_count(1), default=3, help="IK starts per grasp (at most)")
        sp.add_argument("--no-plots", action="store_true")
        sp.add_argument("--mirror", action="store_true",
                        help="mirror left hands into right hands (without it, left hands are refused)")

    s = sub.add_parser("contactpose", help="retarget a ContactPose tree")
    s.add_argument("root")
    common(s), ik(s)
    s = sub.add_parser("keypoints", help="retarget an (N, 21, 3) .npy/.npz file")
    s.add_argument("file")
    common(s), ik(s)
    from retargeting.sequence import SequenceOptions

    d = SequenceOptions()
    s.add_argument("--sequence", action="store_true",
                   help="the frames are one motion (video, teleoperation): solved in order, each warm-started from "
                   "the previous one, with a penalty on the change, an optional speed limit and an optional "
                   "low-pass filter")
    s.add_argument("--smooth", type=_weight, default=None, metavar="W",
                   help=f"--sequence: weight of |z_t - z_(t-1)|^2 in the IK cost, m^2 per rad^2 (default {d.smooth:g}: "
                   f"a 0.1 rad change costs as much as {1000 * 0.1 * math.sqrt(d.smooth):.1f} mm of keypoint error)")
    s.add_argument("--filter-alpha", type=_alpha, default=None, metavar="A",
                   help="--sequence: low-pass filter of the output, y = A x + (1 - A) y_prev "
                   f"(default {d.filter_alpha:g}: no filter)")
    s.add_argument("--max-step-rad", type=_positive_rad, default=None, metavar="R",
                   help="--sequence: joint speed limit, every independent joint moves at most R rad per frame "
                   f"(a box of the IK: the bound holds by construction; default {SEQUENCE_MAX_STEP:g})")
    s = sub.add_parser("synthetic", help="retarget synthetic human grasps")
    s.add_argument("--n", type=_count(1), default=500)
    common(s), ik(s)
    s = sub.add_parser("joints", help="PCA of a joint / command dataset")
    s.add_argument("file", help="an .npz file (--format npz) or an sh_eigen folder (--format sh_eigen)")
    common(s)
    s.add_argument("--format", default="npz", choices=("npz", "sh_eigen"),
                   help="npz: 'commands' or 'joints' arrays; sh_eigen: the authors' ShadowHand fits of ContactPose")
    s.add_argument("--wrist", default="hold", choices=("hold", "data"),
                   help="sh_eigen: hold the wrist at 0 rad (default: the fit leaves it unconstrained) or use its columns")
    s.add_argument("--plot-eigengrasps", type=_count(1), default=3, metavar="K", help="eigengrasps shown in eigengrasps.png")
    s.add_argument("--no-plots", action="store_true")
    s = sub.add_parser("designed", help="hand-designed eigengrasps from named postures")
    common(s)
    s.add_argument("--no-plots", action="store_true")
    s = sub.add_parser("bench", help="IK speed and accuracy")
    s.add_argument("--n", type=_count(1), default=200)
    common(s, out_required=False)
    return p


def ik_options(args: argparse.Namespace):
    """The :class:`retargeting.ik.IKOptions` of ``--free-wrist``, ``--starts`` and ``--seed``."""
    from retargeting.ik import IKOptions

    return IKOptions(free_wrist=args.free_wrist, n_starts=args.starts, seed=args.seed)


def sequence_options(args: argparse.Namespace):
    """The :class:`retargeting.sequence.SequenceOptions` of ``--sequence`` (``None`` without it);
    its weights without ``--sequence``, and ``--jobs`` with it, are refused."""
    from retargeting.sequence import SequenceOptions

    smooth, alpha = getattr(args, "smooth", None), getattr(args, "filter_alpha", None)
    step = getattr(args, "max_step_rad", None)
    if not getattr(args, "sequence", False):
        given = [f for f, v in (("--smooth", smooth), ("--filter-alpha", alpha), ("--max-step-rad", step))
                 if v is not None]
        if given:
            raise ValueError(f"{given[0]} is a weight of --sequence; pass --sequence to retarget the frames as a motion")
        return None
    if args.jobs > 1:
        raise ValueError(f"--sequence solves the frames in order in one process; --jobs {args.jobs} cannot be used with it")
    d = SequenceOptions()
    return SequenceOptions(smooth=d.smooth if smooth is None else smooth,
                           filter_alpha=d.filter_alpha if alpha is None else alpha,
                           max_step=SEQUENCE_MAX_STEP if step is None else step)
