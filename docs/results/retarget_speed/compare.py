"""Paired speed check: ``dextgen-retarget keypoints --sequence`` against dex-retargeting's vector
mode, on the ShadowHand, the same frames, one thread, interleaved rounds (A B A B ...).

A (ours): :func:`retargeting.sequence.retarget_sequence`, the function the CLI calls for
``dextgen-retarget keypoints FILE --hand shadow --sequence --no-plots --json``, with the options
the CLI's own parser gives those flags (``dextgen.retarget_args``), the robot and correspondence
built once outside the timing. Its time per frame is the ``ms_per_grasp`` the CLI reports (IK
targets + solve, ``seconds_ik``); the whole call (wall) is printed too.

B (dex-retargeting): ``RetargetingConfig.build()`` of ``shadow_dextgen_vector.yml`` on our hand's
URDF (``shadow_urdf.py``), then ``retargeter.retarget(ref_value)`` over the frames in order (its
warm start from the previous frame, its low-pass filter). Its input per frame: the keypoints
put into the robot's frame (the project's wrist frame ``retargeting.preprocess.palm_frame`` of the
frame onto that of our hand's keypoints at the reference posture) and the ten vectors of the
config's keypoint pairs. Its time per frame includes that preparation; the solve alone is printed
too.

Quality, on the frames ours kept (the others fail its bone-length check), outside the timing: the
median distance (mm) of our five fingertip sites to two sets of fingertip targets, for ours, dex's
output and dex's unfiltered optimum (``last_qpos``): ``vs_our_targets``, our IK's targets
(:class:`retargeting.preprocess.TargetMaker`: chain bases at the reference posture, bone directions
turned by the per-chain rest rotations, our bone lengths; ours against them is the CLI's
``fingertip_mm_median``), and ``vs_keypoints``, the frame's keypoints in the robot frame (dex's
own targets: its tip vectors start at the wrist, which is at our wrist frame on both sides). The
two retargeters pose different problems from the same keypoints, so each is best against its own.
Also the largest frame-to-frame joint change of each (``retargeting.sequence.joint_jumps``).

One JSON line for the setup, one per round, one summary (medians over rounds)::

    PYTHONPATH=/tmp/dexpkgs .venv/bin/python docs/results/retarget_speed/compare.py --rounds 3
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ[_v] = "1"  # before numpy / torch are imported

import argparse  # noqa: E402
import contextlib  # noqa: E402
import gc  # noqa: E402
import glob  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from importlib import metadata  # noqa: E402
from types import SimpleNamespace  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, REPO)
sys.path.insert(0, HERE)

import numpy as np  # noqa: E402


class _CountingStream:
    """Where dex-retargeting's ``print(e)`` of a failed optimisation goes: stderr, counted (stdout
    carries the JSON lines)."""

    def __init__(self) -> None:
        self.lines = 0

    def write(self, s: str) -> int:
        if s.strip():
            self.lines += 1
        return sys.stderr.write(s)

    def flush(self) -> None:
        sys.stderr.flush()


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _motion(path: str, contactpose: str) -> np.ndarray:
    if not os.path.exists(path):
        from retargeting.motion import main as motion_main

        with contextlib.redirect_stdout(sys.stderr):
            motion_main(["--contactpose", contactpose, "--seed", "0", "--out", path])
    return np.load(path)


class Ours:
    """A: the CLI's ``--sequence`` path, in-process."""

    def __init__(self, motion_path: str) -> None:
        from dextgen.retarget_args import build_parser, ik_options, sequence_options
        from retargeting.hand_files import correspondence
        from retargeting.robot_hand import RobotHand

        argv = ["keypoints", motion_path, "--hand", "shadow", "--sequence", "--no-plots", "--json", "--out", "/tmp/unused"]
        args = build_parser("dextgen-retarget").parse_args(argv)
        self.argv = argv
        self.ik = ik_options(args)
        self.seq = sequence_options(args)
        self.threshold = args.threshold_mm / 1000.0
        self.robot = RobotHand.from_hand("shadow")
        self.table = correspondence("shadow")

    def run(self, points: np.ndarray):
        from retargeting.sequence import retarget_sequence

        gc.collect()
        t0 = time.perf_counter()
        result = retarget_sequence(points, "shadow", robot=self.robot, table=self.table, options=self.ik,
                                   sequence=self.seq, residual_threshold=self.threshold, progress=False)
        return result, time.perf_counter() - t0


class Dex:
    """B: dex-retargeting's vector mode on our hand's URDF."""

    def __init__(self, config: str, urdf_dir: str, robot, table, alpha: float | None) -> None:
        from dex_retargeting.retargeting_config import RetargetingConfig
        from retargeting.keypoints import N_KEYPOINTS
        from retargeting.preprocess import palm_frame

        RetargetingConfig.set_default_urdf_dir(urdf_dir)
        override = None if alpha is None else {"low_pass_alpha": alpha}
        self.config = RetargetingConfig.load_from_file(config, override=override)
        self.config_path = config
        self.origin_idx, self.task_idx = (np.asarray(a, dtype=int) for a in self.config.target_link_human_indices)
        self.palm_frame = palm_frame
        # our hand's keypoints at the reference posture, keypoint order: the frame the vectors are in
        ids = [robot.frame_id(table.link(k).frame) for k in range(N_KEYPOINTS)]
        ref = robot.frame_positions(robot.q_from_z(robot.z_ref), ids)
        self.R_r, self.o_r = palm_frame(ref)
        r = self.build()
        names = r.optimizer.robot.dof_joint_names
        self.to_ours = np.array([names.index(n) for n in robot.joint_names])  # dex q -> our joint order

    def build(self):
        # build() writes the URDF again into a new tempfile.mkdtemp folder and leaves it: remove ours
        pattern = os.path.join(tempfile.gettempdir(), "dex_retargeting-*")
        before = set(glob.glob(pattern))
        try:
            with contextlib.redirect_stdout(sys.stderr):
                return self.config.build()
        finally:
            for d in set(glob.glob(pattern)) - before:
                shutil.rmtree(d, ignore_errors=True)

    def robot_frame(self, p: np.ndarray) -> np.ndarray:
        """(21, 3) keypoints in our hand's frame (wrist frame onto the reference wrist frame)."""
        R_h, o_h = self.palm_frame(p)
        return self.o_r + (p - o_h) @ R_h @ self.R_r.T

    def run(self, points: np.ndarray) -> dict:
        retargeter = self.build()
        opt = retargeter.optimizer
        qs, raw = [], []
        prep = solve = 0.0
        sink = _CountingStream()
        gc.collect()
        with contextlib.redirect_stdout(sink):
            for p in points:
                t0 = time.perf_counter()
                kp = self.robot_frame(p)
                ref = kp[self.task_idx] - kp[self.origin_idx]
                t1 = time.perf_counter()
                qs.append(retargeter.retarget(ref))
                t2 = time.perf_counter()
                raw.append(retargeter.last_qpos)
                prep += t1 - t0
                solve += t2 - t1
        full_raw = []
        for z in raw:  # the optimiser's own (unfiltered) solution as a full configuration
            q = np.zeros(opt.robot.dof)
            q[opt.idx_pin2target] = z
            full_raw.append(opt.adaptor.forward_qpos(q) if opt.adaptor is not None else q)
        return {"q": np.array(qs)[:, self.to_ours], "q_raw": np.array(full_raw)[:, self.to_ours],
                "seconds": prep + solve, "seconds_solve": solve, "errors": sink.lines}


def _tip_distance_mm(robot, tip_ids, q: np.ndarray, targets: np.ndarray) -> float:
    d = [np.linalg.norm(robot.frame_positions(qq, tip_ids) - t, axis=1) for qq, t in zip(q, targets)]
    return float(1000.0 * np.median(np.concatenate(d)))


def _jumps(q: np.ndarray, names: list[str], index: np.ndarray) -> dict:
    from retargeting.sequence import joint_jumps

    return joint_jumps(SimpleNamespace(joints=q, joint_names=names, source_index=index))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--motion", default="/tmp/seqm/cp_s0.npy",
                   help="(N, 21, 3) keypoints; written by `python -m retargeting.motion --contactpose ... --seed 0` if missing")
    p.add_argument("--contactpose", default=os.path.join(REPO, "..", "shared", "data", "contactpose_shadow"))
    p.add_argument("--frames", type=int, default=None, help="use the first N frames only (a check, not a timing)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--warmup", type=int, default=20, help="frames each side runs once, untimed, before the rounds")
    p.add_argument("--config", default=os.path.join(HERE, "shadow_dextgen_vector.yml"))
    p.add_argument("--urdf-dir", default="/tmp/dexshadow", help="where the URDF of our hand is written")
    p.add_argument("--dex-alpha", type=float, default=None, help="override the config's low_pass_alpha")
    p.add_argument("--out", default=None, help="also write the JSON lines to this file")
    args = p.parse_args(argv)

    for d in ("/tmp/dexpkgs",):  # where the brief installs dex-retargeting (after the venv's own packages)
        if os.path.isdir(d) and d not in sys.path:
            sys.path.append(d)
    import torch

    torch.set_num_threads(1)
    with contextlib.suppress(RuntimeError):
        torch.set_num_interop_threads(1)
    from retargeting.preprocess import TargetMaker, left_hands
    from retargeting.sequence import fingertip_rows
    from shadow_urdf import check_urdf, write_urdf

    lines: list[str] = []

    def emit(obj: dict) -> None:
        line = json.dumps(obj)
        print(line, flush=True)
        lines.append(line)

    points = _motion(args.motion, args.contactpose)
    if args.frames is not None:
        points = points[: args.frames]
    if left_hands(points).any():
        raise SystemExit("the motion has left hands: the CLI would refuse it without --mirror")
    ours = Ours(args.motion)
    robot, table = ours.robot, ours.table
    urdf = write_urdf(robot, os.path.join(args.urdf_dir, "shadow_dextgen.urdf"))
    urdf_err = check_urdf(robot, urdf)
    dex = Dex(args.config, args.urdf_dir, robot, table, args.dex_alpha)

    rows = fingertip_rows(table)
    tip_ids = [robot.frame_id(table.links[r].frame) for r in rows]
    tip_kp = [table.links[r].keypoint for r in rows]
    tip_targets = np.array([dex.robot_frame(pp)[tip_kp] for pp in points])  # (N, 5, 3), robot frame
    maker = TargetMaker(robot, table)  # our IK's targets (what retarget_sequence fits), for the quality only
    our_tips = np.array([maker.targets(pp)[rows] for pp in points])  # (N, 5, 3)

    emit({"setup": {
        "frames": len(points), "motion": os.path.abspath(args.motion), "rounds": args.rounds, "warmup_frames": args.warmup,
        "ours": {"cli_equivalent": "dextgen-retarget " + " ".join(ours.argv[:2] + ours.argv[2:7]),
                 "ik": ours.ik.__dict__, "sequence": ours.seq.as_dict(), "threshold_m": ours.threshold},
        "dex": {"config": dex.config_path, "urdf": urdf, "urdf_max_link_error_m": urdf_err,
                "low_pass_alpha": dex.config.low_pass_alpha, "scaling_factor": dex.config.scaling_factor,
                "pairs": [[int(a), int(b)] for a, b in zip(dex.origin_idx, dex.task_idx)]},
        "threads": {v: os.environ.get(v) for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
        | {"torch": torch.get_num_threads()},
        "versions": {n: _version(n) for n in ("dex_retargeting", "nlopt", "torch", "pin", "numpy", "mujoco")},
        "cpu_count": os.cpu_count(), "loadavg": os.getloadavg(),
    }})

    if args.warmup > 0:
        ours.run(points[: args.warmup])
        dex.run(points[: args.warmup])

    per_round = []
    for k in range(args.rounds):
        load = os.getloadavg()[0]
        result, wall = ours.run(points)  # A
        d = dex.run(points)  # B
        kept = result.source_index
        row = {
            "round": k + 1,
            "frames": len(points),
            "ours_ms_per_frame": round(result.ms_per_grasp, 4),
            "ours_wall_ms_per_frame": round(1000.0 * wall / len(points), 4),
            "dex_ms_per_frame": round(1000.0 * d["seconds"] / len(points), 4),
            "dex_solve_ms_per_frame": round(1000.0 * d["seconds_solve"] / len(points), 4),
            "ratio_dex_over_ours": round(d["seconds"] / len(points) / (result.ms_per_grasp / 1000.0), 3),
            "ratio_dex_over_ours_wall": round(d["seconds"] / wall, 3),
            "kept": int(result.kept),
            "rejected": dict(result.rejected),
            "fingertip_mm_median": {
                "vs_our_targets": {
                    "ours": round(float(np.median(1000 * result.residuals[:, rows])), 3),
                    "dex": round(_tip_distance_mm(robot, tip_ids, d["q"][kept], our_tips[kept]), 3),
                    "dex_unfiltered": round(_tip_distance_mm(robot, tip_ids, d["q_raw"][kept], our_tips[kept]), 3)},
                "vs_keypoints": {
                    "ours": round(_tip_distance_mm(robot, tip_ids, result.joints, tip_targets[kept]), 3),
                    "dex": round(_tip_distance_mm(robot, tip_ids, d["q"][kept], tip_targets[kept]), 3),
                    "dex_unfiltered": round(_tip_distance_mm(robot, tip_ids, d["q_raw"][kept], tip_targets[kept]), 3)},
            },
            "ours_jumps": _jumps(result.joints, robot.joint_names, kept),
            "dex_jumps": _jumps(d["q"][kept], robot.joint_names, kept),
            "dex_jumps_unfiltered": _jumps(d["q_raw"][kept], robot.joint_names, kept),
            "dex_optimizer_errors": d["errors"],
            "loadavg_1min_before": round(load, 2),
        }
        per_round.append(row)
        emit(row)

    keys = ("ours_ms_per_frame", "ours_wall_ms_per_frame", "dex_ms_per_frame", "dex_solve_ms_per_frame",
            "ratio_dex_over_ours", "ratio_dex_over_ours_wall")
    emit({"summary": {f"{k}_median": float(np.median([r[k] for r in per_round])) for k in keys}
          | {"ratio_dex_over_ours_min": min(r["ratio_dex_over_ours"] for r in per_round),
             "rounds": len(per_round), "frames": len(points)}})
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
