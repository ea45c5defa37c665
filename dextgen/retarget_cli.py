"""``dextgen-retarget``: human grasps -> robot hand joints -> eigengrasp files.

Subcommands (each with ``--hand H --out DIR``; ``--json`` prints one summary object). The
retargeting ones (``contactpose``, ``keypoints``, ``synthetic``) also take a hand given by files
instead of a built-in name: ``--hand-model FILE`` (MJCF or URDF) with ``--correspondence
FILE.yaml`` (:mod:`retargeting.hand_files`; the built-in hands' are ``robots/<hand>/retarget.yaml``):

* ``contactpose ROOT``: a ContactPose tree;
* ``keypoints FILE``: an ``.npy`` / ``.npz`` array of (N, 21, 3) right-hand keypoints (metres);
  with ``--sequence`` the frames are one motion, retargeted in order and smoothly
  (:mod:`retargeting.sequence`: ``--smooth``, ``--filter-alpha``);
* ``synthetic --n N --seed S``: grasps of the built-in synthetic human hand;
* ``joints FILE.npz``: PCA only, of ``commands`` (N, nu) or ``joints`` (N, nq) in the file
  (e.g. a ``retargeted.npz`` written by this tool);
* ``joints FOLDER --format sh_eigen``: PCA of the Dext-Gen authors' ShadowHand joint fits of
  ContactPose (``sh_joints.json`` + ``joint_verification.json``; see ``retargeting/sh_eigen.py``);
* ``designed``: the hand-designed eigengrasps of ``retargeting/postures.py`` (barrett, parallel_jaw);
* ``bench``: IK speed and accuracy on synthetic grasps and on the robot's own keypoints.

Outputs in ``DIR``: ``eigengrasps.json``, ``retargeted.npz`` (joints, commands, residuals,
source index), ``covariance.png``, ``variance.png``, ``eigengrasps.png``.

Here: the subcommands' runs and their outputs; the parser and the flags' meaning are in
:mod:`.retarget_args`, the all-or-none writing into ``--out`` in :mod:`.retarget_staging`.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from collections import Counter
from typing import Any

import numpy as np

from retargeting.hand_source import hand_names
from retargeting.files import sha256_of_array, sha256_of_files
from retargeting.pca import Eigengrasps, fit_pca, variance_explained

from .output import print_result
from .retarget_args import SEQUENCE_MAX_STEP, build_parser, ik_options, sequence_options  # noqa: F401
# main calls the staging steps by these names, through this module (where a test may replace one)
from .retarget_staging import Stopped, StopOnSignals as _StopOnSignals
from .retarget_staging import publish as _publish, stage_out as _stage_out, unstage as _unstage


def _parser() -> argparse.ArgumentParser:
    """The parser (:mod:`.retarget_args`), described by this module's first line."""
    return build_parser(__doc__.split("\n\n")[0].replace("``", ""))


def _write_outputs(args, e: Eigengrasps, commands: np.ndarray, robot,
                   covariance: tuple[np.ndarray, list[str], str] | None = None) -> dict[str, Any]:
    """Eigengrasp file and figures; ``covariance`` = (data, names, title) replaces the commands'."""
    path = os.path.join(args.out, "eigengrasps.json")
    if e.hand in hand_names():
        e.save(path)  # (atomic; a full disk names the file)
    else:
        _save_other_hand(e, path)
    info: dict[str, Any] = {"eigengrasps": path}
    if not getattr(args, "no_plots", False):
        from retargeting.plots import plot_covariance, plot_eigengrasps, plot_variance

        data, names, title = covariance or (commands, e.actuators, "covariance of actuator commands (diagonal zeroed)")
        plot_covariance(data, names, os.path.join(args.out, "covariance.png"), title=title)
        plot_variance(e, os.path.join(args.out, "variance.png"))
        info["eigengrasp_plot"] = plot_eigengrasps(e, robot, os.path.join(args.out, "eigengrasps.png"),
                                                   n=getattr(args, "plot_eigengrasps", 3))
    return info


def _save_other_hand(e: Eigengrasps, path: str) -> None:
    """The eigengrasp file of a hand given by files: the checks of ``Eigengrasps.save`` but the
    one that the hand is an env's (no env knows it; ``load_eigengrasps(path, actuators=...)``
    reads it with its actuator names)."""
    from dextgen_ctrl.hand_maps import check_eigengrasp_arrays, check_variance_ratio
    from retargeting.files import write_json

    check_eigengrasp_arrays(e.mean, e.components, e.scale, path)
    check_variance_ratio(e.explained_variance_ratio, path)
    write_json(path, e.to_dict())


def _summary(result, e: Eigengrasps | None, extra: dict[str, Any]) -> dict[str, Any]:
    res_mm = 1000.0 * result.residuals
    out = {
        "hand": result.hand,
        "n_input": result.n_input,
        "kept": result.kept,
        "rejected": dict(result.rejected),
        "residual_mm_median": float(np.median(res_mm)) if res_mm.size else None,
        "residual_mm_p95": float(np.percentile(res_mm, 95)) if res_mm.size else None,
        "ms_per_grasp": round(result.ms_per_grasp, 4),
        "converged_fraction": float(np.mean(result.converged)) if result.kept else None,
        "variance_2": variance_explained(e, 2) if e else None,
        "variance_7": variance_explained(e, 7) if e else None,
    }
    out.update(extra)
    return out


def _joint_fit_fields(e: Eigengrasps) -> dict[str, Any]:
    """The summary's fields of a fit to joint data (no IK: no residuals, no time per grasp)."""
    return {"residual_mm_median": None, "residual_mm_p95": None, "ms_per_grasp": None,
            "variance_2": variance_explained(e, 2), "variance_7": variance_explained(e, 7)}


def _retarget_and_fit(args, points: np.ndarray, skipped: Counter, source: dict[str, Any],
                      ids: list[str] | None = None) -> dict[str, Any]:
    from retargeting.pipeline import retarget
    from retargeting.preprocess import left_hands, mirror_hands
    from retargeting.robot_hand import RobotHand

    if len(points) == 0:
        raise ValueError("no hands to retarget (the input is empty or every hand was skipped)")
    left = left_hands(points)
    if left.any():
        n_left = int(left.sum())
        if not getattr(args, "mirror", False):
            first = ids[int(np.flatnonzero(left)[0])] if ids else f"hand {int(np.flatnonzero(left)[0])}"
            raise ValueError(f"{n_left} of {len(points)} hands are left hands (first: {first}; the palm normal, index "
                             f"x little MCP from the wrist, points away from the thumb): the retargeting maps right "
                             f"hands; pass --mirror to mirror them into right hands, or give right hands only")
        points = np.array(points, dtype=float)
        points[left] = mirror_hands(points[left])
        source = {**source, "mirrored_left_hands": n_left}
    robot, table = _hand(args)
    seq = sequence_options(args)
    if seq is not None:
        from retargeting.sequence import retarget_sequence

        result = retarget_sequence(points, args.hand, robot=robot, table=table, options=ik_options(args), sequence=seq,
                                   residual_threshold=args.threshold_mm / 1000.0,
                                   progress=not args.json and len(points) > 50)
    else:
        result = retarget(
            points,
            args.hand,
            robot=robot,
            table=table,
            options=ik_options(args),
            residual_threshold=args.threshold_mm / 1000.0,
            jobs=args.jobs,
            progress=not args.json and len(points) > 50,
        )
    result.rejected.update(skipped)
    os.makedirs(args.out, exist_ok=True)
    result.save_npz(os.path.join(args.out, "retargeted.npz"))
    if result.kept < 2:
        raise ValueError(f"only {result.kept} grasp(s) kept out of {result.n_input}; rejected: {dict(result.rejected)}")
    source = dict(source)
    source.update(getattr(args, "hand_files", {}))
    source.update(
        kept=result.kept,
        rejected=dict(result.rejected),
        residual_mm_median=float(np.median(1000 * result.residuals)),
        tool="dextgen-retarget (Pinocchio keypoint IK, retargeting/)",
        command=args.command_line,
    )
    if args.command == "keypoints":
        from retargeting.sequence import fingertip_rows, joint_jumps

        tips = fingertip_rows(table)
        motion = {"sequence": seq.as_dict() if seq is not None else None, **joint_jumps(result),
                  "fingertip_mm_median": float(np.median(1000 * result.residuals[:, tips]))}
        source["sequence"] = motion["sequence"]
    e = fit_pca(result.commands, args.hand, robot.actuator_names, source=source)
    info = _write_outputs(args, e, result.commands, robot)
    if args.command == "keypoints":
        info = {**motion, **info}
    info = {**getattr(args, "hand_files", {}), **info}
    return _summary(result, e, info)


def _hand(args):
    """``(robot, correspondence)``: the built-in ``--hand``, or the hand of ``--hand-model`` and
    ``--correspondence`` (every field and frame checked before anything is written; ``args.hand``
    becomes the file's hand name)."""
    from retargeting.hand_files import correspondence
    from retargeting.robot_hand import RobotHand

    model, corr = getattr(args, "hand_model", None), getattr(args, "correspondence", None)
    if model is None and corr is None:
        return RobotHand.from_hand(args.hand), correspondence(args.hand)
    from retargeting.hand_files import check_frames, read_correspondence, read_hand_model

    if model is None or corr is None:
        given, missing = ("--hand-model", "--correspondence") if corr is None else ("--correspondence", "--hand-model")
        raise ValueError(f"{given} needs {missing}: a hand given by files is a model and its correspondence")
    if args.hand_given:
        raise ValueError(f"--hand {args.hand} names a built-in hand; with --hand-model and --correspondence "
                         f"the hand is given by files (leave --hand out)")
    table = read_correspondence(corr)
    robot = RobotHand(read_hand_model(model), name=table.hand)
    check_frames(table, robot, corr)
    args.hand = table.hand
    args.hand_files = {"hand_model": os.path.abspath(model), "correspondence": os.path.abspath(corr),
                       "hand_files_sha256": sha256_of_files([model, corr])}
    return robot, table


def _cmd_sh_eigen(args) -> dict[str, Any]:
    """PCA of the sh_eigen ShadowHand fits of ContactPose (verified rows, mapped and clipped)."""
    from retargeting.files import atomic_write
    from retargeting.robot_hand import RobotHand
    from retargeting.sh_eigen import SH_EIGEN_NAMES, WRIST_COLUMNS, ShadowColumnMap, read_sh_eigen

    if args.hand != "shadow":
        raise ValueError(f"--format sh_eigen holds ShadowHand joints; it cannot be used with --hand {args.hand}")
    data = read_sh_eigen(args.file)
    if len(data) < 2:
        raise ValueError(f"{args.file}: only {len(data)} verified row(s); PCA needs at least 2")
    robot = RobotHand.from_hand("shadow")
    cmap = ShadowColumnMap(robot)
    hold = {n: 0.0 for n in WRIST_COLUMNS} if args.wrist == "hold" else {}
    mapped = cmap.map(data.angles, where=os.path.join(args.file, "sh_joints.json"), hold=hold)
    wrist = ("held at 0 rad (our keyframe): the fit leaves wr2 at its random start and wr1 is redundant with its "
             "global rotation" if hold else "from the data's wr2, wr1 columns")
    source = {
        "description": "ContactPose human grasps (Brahmbhatt et al., ECCV 2020), fitted to the ShadowHand by the "
        "Dext-Gen authors (amacati/sh_eigen: saves/sh_joints.json, saves/joint_verification.json; MIT licence, "
        "copyright 2022 Martin Schuck, see LICENSE-contactpose-sh_eigen); verified rows only, mapped onto our "
        "ShadowHand's actuators by retargeting/sh_eigen.py",
        "dataset": "ContactPose",
        "fits": "amacati/sh_eigen (MIT)",
        "inputs_sha256": sha256_of_files(data.files),
        "n_input": data.n_input,
        "kept": len(data),
        "rejected": dict(data.rejected),
        "clipped": mapped.clipped,
        "wrist": wrist,
        "mapping": cmap.table(),
        "tool": "dextgen-retarget joints --format sh_eigen (retargeting/sh_eigen.py)",
        "command": args.command_line,
    }
    e = fit_pca(mapped.commands, "shadow", robot.actuator_names, source=source)
    os.makedirs(args.out, exist_ok=True)
    q = np.array([robot.q_from_z(z) for z in mapped.z])

    def write(f):
        np.savez(f, joints=q, joint_names=np.array(robot.joint_names), commands=mapped.commands,
                 actuator_names=np.array(robot.actuator_names), source_index=data.index,
                 sh_angles=data.angles, sh_names=np.array(SH_EIGEN_NAMES), fit_cost=data.cost)

    atomic_write(os.path.join(args.out, "retargeted.npz"), write)
    labels = [f"{c.name} ({c.joint})" for c in cmap.columns]
    Xz = mapped.z[:, [robot.z_names.index("robot0:" + c.joint) for c in cmap.columns]]
    info = _write_outputs(args, e, mapped.commands, robot,
                          covariance=(Xz, labels, "covariance of the joint data, rad² (diagonal zeroed)"))
    e_rad = fit_pca(data.angles, "shadow", list(SH_EIGEN_NAMES), value_range=None)  # (radians: not a file)
    return {
        "hand": "shadow",
        "n_input": data.n_input,
        "kept": len(data),
        "rejected": dict(data.rejected),
        "clipped": mapped.clipped,
        "clipped_max_rad": {k: round(v, 4) for k, v in mapped.clipped_max_rad.items()},
        "wrist": args.wrist,
        **_joint_fit_fields(e),
        "variance_2_data_radians": variance_explained(e_rad, 2),
        "variance_7_data_radians": variance_explained(e_rad, 7),
        **info,
    }


def _cmd_joints(args) -> dict[str, Any]:
    from retargeting.robot_hand import RobotHand

    if args.format == "sh_eigen":
        return _cmd_sh_eigen(args)
    if os.path.isdir(args.file):
        hint = ": pass --format sh_eigen" if os.path.isfile(os.path.join(args.file, "sh_joints.json")) else ""
        raise ValueError(f"{args.file}: is a folder; --format npz (the default) reads an .npz file, --format "
                         f"sh_eigen a folder of the authors' ShadowHand fits (sh_joints.json, "
                         f"joint_verification.json){hint}")
    if not os.path.isfile(args.file):
        raise FileNotFoundError(f"{args.file}: no such file")
    robot = RobotHand.from_hand(args.hand)
    try:
        data = np.load(args.file, allow_pickle=False)
    except Exception as e:
        raise ValueError(f"{args.file}: not a readable .npz file ({e})") from e
    if not hasattr(data, "keys"):
        raise ValueError(f"{args.file}: expected an .npz archive with 'commands' or 'joints'")
    if "commands" in data:
        U = np.asarray(data["commands"], dtype=float)
        if U.ndim != 2 or U.shape[1] != robot.nu:
            raise ValueError(f"{args.file}: field 'commands' has shape {U.shape}, expected (N, {robot.nu}) for {args.hand}")
        if "actuator_names" in data and list(data["actuator_names"]) != robot.actuator_names:
            raise ValueError(f"{args.file}: field 'actuator_names' does not match the {args.hand} actuators {robot.actuator_names}")
    elif "joints" in data:
        Q = np.asarray(data["joints"], dtype=float)
        if "joint_names" in data:
            names = [str(n) for n in data["joint_names"]]
            missing = [n for n in robot.joint_names if n not in names]
            if missing:
                raise ValueError(f"{args.file}: field 'joint_names' lacks {missing}")
            Q = Q[:, [names.index(n) for n in robot.joint_names]]
        if Q.ndim != 2 or Q.shape[1] != robot.nq:
            raise ValueError(f"{args.file}: field 'joints' has shape {Q.shape}, expected (N, {robot.nq}) for {args.hand}")
        U = np.array([robot.actuator_commands(q) for q in Q])
    else:
        raise ValueError(f"{args.file}: needs a field 'commands' (N, {robot.nu}) or 'joints' (N, {robot.nq})")
    if not np.all(np.isfinite(U)):
        raise ValueError(f"{args.file}: contains NaN or inf")
    source = {"description": f"PCA of the joint dataset {os.path.abspath(args.file)}", "inputs_sha256": sha256_of_files([args.file])}
    e = fit_pca(U, args.hand, robot.actuator_names, source=source)
    os.makedirs(args.out, exist_ok=True)
    info = _write_outputs(args, e, U, robot)
    return {
        "hand": args.hand,
        "kept": int(len(U)),
        "rejected": {},
        **_joint_fit_fields(e),
        **info,
    }


def _cmd_designed(args) -> dict[str, Any]:
    from retargeting.postures import designed_eigengrasps, posture_commands, POSTURES
    from retargeting.robot_hand import RobotHand

    robot = RobotHand.from_hand(args.hand)
    e = designed_eigengrasps(args.hand, robot)
    _, U = posture_commands(robot, POSTURES[args.hand])
    os.makedirs(args.out, exist_ok=True)
    info = _write_outputs(args, e, U, robot)
    return {"hand": args.hand, "kept": len(U), "rejected": {}, **_joint_fit_fields(e), **info}


def _cmd_bench(args) -> dict[str, Any]:
    from benchmarks.retarget import run_bench

    return run_bench(args.hand, n=args.n, seed=args.seed)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    args.hand_given = args.hand is not None
    if args.hand is None and getattr(args, "hand_model", None) is None:
        args.hand = "shadow"
    args.command_line = "dextgen-retarget " + " ".join(sys.argv[1:] if argv is None else argv)
    out = getattr(args, "out", None)
    staging = None
    published = False
    stopper = _StopOnSignals()
    with stopper.installed():
        try:
            try:
                if out is not None and args.command != "bench":
                    # Written into a temporary folder, then moved in file by file: a failed or
                    # stopped run leaves the folder as it was; a successful one adds or (with
                    # --force) replaces its own files.
                    with stopper.held():
                        staging = args.out = _stage_out(out)
                summary = _run(args)
                if staging is not None:
                    with stopper.held():  # all of the run's files, or none of them
                        _publish(staging, out, args.force)
                        published = True
                    summary = _unstage(summary, staging, out)
            finally:
                if staging is not None:
                    with stopper.held():
                        shutil.rmtree(staging, ignore_errors=True)  # ours (empty of files once published)
        except Stopped as e:
            if published:
                print(f"dextgen-retarget: stopped by {e} after writing its outputs to --out {out}", file=sys.stderr)
            else:
                kept = f"--out {out} is as it was" if staging is not None else "nothing was written"
                print(f"dextgen-retarget: stopped by {e}; {kept}: run the same command again to start over",
                      file=sys.stderr)
            return 128 + e.signum
        except (ValueError, OSError, KeyError, RuntimeError) as e:
            text = str(e) if staging is None else str(e).replace(staging, os.path.normpath(out))  # (the user's path)
            print(f"dextgen-retarget: error: {text}", file=sys.stderr)
            return 2
    print_result(summary, args.json)
    return 0


def _run(args: argparse.Namespace) -> dict[str, Any]:
    """The subcommand (its outputs under ``args.out``); returns the summary."""
    if args.command == "contactpose":
        from retargeting.readers import read_contactpose

        ks = read_contactpose(args.root)
        src = {"description": ks.description, "inputs_sha256": sha256_of_files(ks.files), "n_files": len(ks.files)}
        summary = _retarget_and_fit(args, ks.points, ks.skipped, src, ks.ids)
    elif args.command == "keypoints":
        from retargeting.readers import read_keypoints

        ks = read_keypoints(args.file)
        src = {"description": ks.description, "inputs_sha256": sha256_of_files(ks.files)}
        summary = _retarget_and_fit(args, ks.points, ks.skipped, src, ks.ids)
    elif args.command == "synthetic":
        from retargeting.human_hand import synthetic_grasps

        g = synthetic_grasps(args.n, args.seed)
        counts = Counter(g.labels)
        src = {
            "description": f"SYNTHETIC grasps, not human data: {args.n} grasps of the kinematic human hand "
            f"of retargeting/human_hand.py (seed {args.seed}; types {dict(sorted(counts.items()))})",
            "inputs_sha256": sha256_of_array(g.points),
        }
        summary = _retarget_and_fit(args, g.points, Counter(), src)
    elif args.command == "joints":
        summary = _cmd_joints(args)
    elif args.command == "designed":
        summary = _cmd_designed(args)
    else:
        summary = _cmd_bench(args)
    return summary


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
