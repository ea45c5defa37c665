"""Human keypoints -> robot joints -> normalised actuator commands -> eigengrasps, in one place.

:func:`retarget` checks every hand (rejections counted per reason), makes the IK targets, solves
the IK (warm-started from the previous grasp of the same worker), rejects solutions whose weighted
RMS keypoint residual exceeds ``residual_threshold`` (reason ``residual``) and converts the kept
ones to the env's actuator commands. ``jobs > 1`` splits the grasps over worker processes
(:func:`_worker_pool`): they leave SIGINT to this process and end with the call, also when
it is interrupted.
"""

from __future__ import annotations

import signal
import threading
import time
from collections import Counter
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from dextgen_common.signals import STOP_SIGNALS, signal_handlers
from retargeting.correspondence import Correspondence
from retargeting.hand_files import correspondence
from retargeting.ik import IKOptions, Retargeter
from retargeting.preprocess import TargetMaker, check_hand, keypoint_array
from retargeting.robot_hand import RobotHand


@dataclass
class RetargetResult:
    hand: str
    joint_names: list[str]
    actuator_names: list[str]
    link_names: list[str]  # robot frame of every residual column
    joints: np.ndarray  # (K, nq) kept grasps, full configuration (Pinocchio / MuJoCo joint order)
    commands: np.ndarray  # (K, nu) normalised actuator commands
    residuals: np.ndarray  # (K, L) distance of each link to its target (m)
    source_index: np.ndarray  # (K,) index of the grasp in the input
    converged: np.ndarray  # (K,) bool
    rejected: Counter = field(default_factory=Counter)
    n_input: int = 0
    seconds_ik: float = 0.0  # total IK time (summed over workers)

    @classmethod
    def of_rows(cls, hand: str, robot: RobotHand, frame_ids, rows: dict[str, list], rejected: Counter,
                n_input: int, seconds_ik: float) -> RetargetResult:
        """The result of ``robot``'s kept grasps ``rows`` (per field ``idx``, ``q``, ``u``, ``res``,
        ``conv`` a list, a row a grasp), with residuals at its frames ``frame_ids``."""
        def stacked(key: str, shape: tuple[int, ...], dtype=float) -> np.ndarray:
            return np.array(rows[key], dtype=dtype).reshape((len(rows[key]),) + shape)

        return cls(
            hand=hand,
            joint_names=list(robot.joint_names),
            actuator_names=list(robot.actuator_names),
            link_names=[robot.model.frames[f].name for f in frame_ids],
            joints=stacked("q", (robot.nq,)),
            commands=stacked("u", (robot.nu,)),
            residuals=stacked("res", (len(frame_ids),)),
            source_index=stacked("idx", (), int),
            converged=stacked("conv", (), bool),
            rejected=rejected,
            n_input=n_input,
            seconds_ik=seconds_ik,
        )

    @property
    def kept(self) -> int:
        return int(self.joints.shape[0])

    @property
    def ms_per_grasp(self) -> float:
        n = self.n_input - sum(v for k, v in self.rejected.items() if k != "residual")
        return 1000.0 * self.seconds_ik / max(n, 1)

    def save_npz(self, path: str) -> None:
        from retargeting.files import atomic_write

        def write(f):
            np.savez(
                f,
                joints=self.joints,
                joint_names=np.array(self.joint_names),
                commands=self.commands,
                actuator_names=np.array(self.actuator_names),
                residuals=self.residuals,
                link_names=np.array(self.link_names),
                source_index=self.source_index,
                converged=self.converged,
            )

        atomic_write(path, write)


@dataclass
class _Job:
    mjcf: str
    hand: str
    table: Correspondence
    options: IKOptions
    residual_threshold: float


_WORKER: dict = {}


def _setup(job: _Job) -> tuple[RobotHand, TargetMaker, Retargeter]:
    key = (job.hand, id(job))
    if _WORKER.get("key") != key:
        robot = RobotHand(job.mjcf, job.hand)
        maker = TargetMaker(robot, job.table)
        origin = maker.robot_points[0] if job.table.mode == "chain" else None
        solver = Retargeter(robot, maker.frame_ids, maker.weights, job.options, origin=origin)
        _WORKER.update(key=key, parts=(robot, maker, solver))
    return _WORKER["parts"]


def _run_chunk(args: tuple[_Job, np.ndarray, np.ndarray]) -> dict:
    job, idx, points = args
    robot, maker, solver = _setup(job)
    out = {"idx": [], "q": [], "u": [], "res": [], "conv": [], "rejected": Counter(), "seconds": 0.0}
    wsum = float(maker.weights.sum())
    z_prev = None
    for i, p in zip(idx, points):
        reason = check_hand(p)
        if reason is not None:
            out["rejected"][reason] += 1
            continue
        t0 = time.perf_counter()
        sol = solver.solve(maker.targets(p), z_prev)
        out["seconds"] += time.perf_counter() - t0
        rms = float(np.sqrt(np.sum(maker.weights * sol.residuals**2) / wsum))
        if rms > job.residual_threshold:
            out["rejected"]["residual"] += 1
            continue
        z_prev = sol.z
        out["idx"].append(int(i))
        out["q"].append(sol.q)
        out["u"].append(robot.actuator_commands(sol.q))
        out["res"].append(sol.residuals)
        out["conv"].append(sol.converged)
    return out


def _worker_init() -> None:
    """A pool worker ignores SIGINT (a Ctrl-C reaches the whole process group: the parent
    alone handles it and ends its workers) and dies on SIGTERM and SIGHUP (the defaults,
    whatever handlers it inherited from its parent through fork). It starts with these signals
    blocked (:func:`_worker_pool`) and unblocks them once its own handlers are set, so that
    one arriving while it starts never runs the parent's handler in it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for s in STOP_SIGNALS:
        if s != signal.SIGINT:
            signal.signal(s, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


@contextmanager
def _stop_signals_held() -> Iterator[None]:
    """A block that SIGINT, SIGTERM and SIGHUP do not cut into, for starting the workers. In
    this thread they are blocked: a worker forked here starts with them blocked and unblocks
    them in :func:`_worker_init`, its own handlers set. In the main thread a Python handler of
    them (which runs there whichever thread the signal reached) is deferred to the block's end,
    so that none raises half-way through the pool's start (a worker started and not yet
    known to the pool would outlive it)."""
    pending: list[int] = []
    defer: dict[int, object] = {}
    if threading.current_thread() is threading.main_thread():
        defer = {s: lambda signum, _frame: pending.append(signum) for s in STOP_SIGNALS
                 if callable(signal.getsignal(s))}  # (an ignored or default signal stays so)
    mask = None
    try:
        with signal_handlers(defer):  # (given back before the mask: a blocked one runs its own handler)
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS) if hasattr(signal, "pthread_sigmask") else None
            yield
    finally:
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # (one blocked meanwhile runs its handler now)
        if pending:
            signal.raise_signal(pending[0])  # (its own handler runs now; later ones count as repeats)


@contextmanager
def _worker_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """``jobs`` worker processes (:func:`_worker_init`), started at once and whole
    (:func:`_stop_signals_held`). Whatever ends the ``with`` block early (an error,
    KeyboardInterrupt, an exception that a signal handler raises) terminates the workers and
    waits for them, so none outlives it (``ProcessPoolExecutor``'s own shutdown would first
    let them work through the chunks already handed out). It also waits for the pool's manager
    thread, which closes the pool's wake-up pipe once it sees its workers gone: on Python 3.11
    the interpreter's exit hook writes to that pipe unlocked, and a manager thread still closing
    it then makes the exit print an ``OSError`` traceback."""
    ex = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init)
    try:
        with _stop_signals_held():
            for _ in range(jobs):  # (a no-op each: submitting starts the workers)
                ex.submit(int)
        yield ex
    except BaseException:
        procs = list((getattr(ex, "_processes", None) or {}).values())
        manager = getattr(ex, "_executor_manager_thread", None)  # (shutdown forgets it)
        ex.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.join()
        if manager is not None and manager is not threading.current_thread():
            manager.join(timeout=30)
        raise
    ex.shutdown(wait=True)


def retarget(
    points: np.ndarray,
    hand: str,
    robot: RobotHand | None = None,
    table: Correspondence | None = None,
    options: IKOptions | None = None,
    residual_threshold: float = 0.02,
    jobs: int = 1,
    progress: bool = False,
    chunk: int = 64,
) -> RetargetResult:
    """Retarget (N, 21, 3) human keypoints to ``hand`` (see module docstring)."""
    points = keypoint_array(points)
    robot = robot or RobotHand.from_hand(hand)
    table = table or correspondence(hand)
    job = _Job(robot.mjcf, hand, table, options or IKOptions(), residual_threshold)
    n = len(points)
    pieces = [(job, np.arange(s, min(s + chunk, n)), points[s : s + chunk]) for s in range(0, n, chunk)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, unit="grasp", desc=f"retarget {hand}", leave=False)
    results = []
    try:
        if jobs > 1 and len(pieces) > 1:
            with _worker_pool(jobs) as ex:
                for r in ex.map(_run_chunk, pieces):
                    results.append(r)
                    if bar:
                        bar.update(chunk)
        else:
            _WORKER.clear()
            for piece in pieces:
                results.append(_run_chunk(piece))
                if bar:
                    bar.update(len(piece[1]))
    finally:  # (also when interrupted: no half-drawn bar left above the message)
        if bar:
            bar.close()
    maker = TargetMaker(robot, table)
    rejected: Counter = Counter()
    for r in results:
        rejected.update(r["rejected"])
    rows = {key: [x for r in results for x in r[key]] for key in ("idx", "q", "u", "res", "conv")}
    return RetargetResult.of_rows(hand, robot, maker.frame_ids, rows, rejected, n,
                                  float(sum(r["seconds"] for r in results)))
