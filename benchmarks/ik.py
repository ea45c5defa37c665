"""The palm-pose controller with physics: its step time, and how well it tracks reachable targets.

The controller runs every control period, so its step must stay far below the period; the
tracking errors are those of the simulated palm, not of the IK model (``dextgen bench ik``;
:func:`bench_ik`). The target sampler and tracker serve the controller tests too.
"""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import time

import mujoco
import numpy as np

from dextgen_ctrl.controller import PalmPoseController
from dextgen_ctrl.rotations import geodesic_angle
from dextgen_ctrl.scene import ARM_ACTUATORS, ARM_JOINTS, load_scene

__all__ = ["SimArm", "bench_ik", "sample_palm_target", "track"]

POS_TOL, ROT_TOL = 0.005, 0.05  #: "reached": palm within 5 mm and 0.05 rad
N_PERIODS = 25  #: periods per target (1 s)
PHYSICS_STEPS = 20  #: physics steps per control period


#: Spread (rad) of the random arm configurations around the neutral posture (per joint): at
#: most what the Panda's joint velocity limits allow in 0.7 s, so a target can be reached in 1 s.
JOINT_SPREAD = np.array([1.0, 0.9, 1.0, 0.9, 1.3, 0.9, 1.5])


def sample_palm_target(rng: np.random.Generator, controller: PalmPoseController,
                       max_tilt: float = np.pi / 2) -> tuple[np.ndarray, np.ndarray]:
    """A reachable palm pose: the palm site of a random arm configuration (neutral posture
    + uniform noise of :data:`JOINT_SPREAD`, inside the joint limits) whose palm is over the
    table (x in [0.3, 0.75], |y| <= 0.3, z in [0.12, 0.5] m), within ``max_tilt`` of facing down,
    with the flange and the wrist links at least 0.1 m and the hand at least 0.03 m above the table. Uses the controller's
    kinematic model (the hand posture of its last sync)."""
    m = controller.ik_model
    d = mujoco.MjData(m)
    lo, hi = m.jnt_range[:, 0] + 0.05, m.jnt_range[:, 1] - 0.05
    neutral = np.asarray(controller.params.neutral_posture)
    palm = m.site("palm").id
    links = [m.body(f"panda_link{i}").id for i in (4, 5, 6, 7, 8)]
    table = m.geom("table").id
    hand_geoms = [g for g in range(m.ngeom) if m.geom_contype[g] and m.body(m.geom_bodyid[g]).name.startswith("hand/")]
    fromto = np.zeros(6)
    for _ in range(10000):
        d.qpos[:] = np.clip(neutral + rng.uniform(-1, 1, 7) * JOINT_SPREAD, lo, hi)
        mujoco.mj_kinematics(m, d)
        pos, rot = d.site_xpos[palm].copy(), d.site_xmat[palm].reshape(3, 3).copy()
        if not (0.3 <= pos[0] <= 0.75 and abs(pos[1]) <= 0.3 and 0.12 <= pos[2] <= 0.5):
            continue
        if np.arccos(np.clip(-rot[2, 2], -1, 1)) > max_tilt or d.xpos[links, 2].min() < 0.1:
            continue
        if min(mujoco.mj_geomDistance(m, d, g, table, 0.05, fromto) for g in hand_geoms) < 0.03:
            continue
        return pos, rot
    raise RuntimeError("no reachable palm target found")  # pragma: no cover


def track(controller, position: np.ndarray, rotation: np.ndarray,
          n_periods: int = N_PERIODS, timings: list[float] | None = None,
          sim: tuple[mujoco.MjModel, mujoco.MjData] | None = None) -> dict:
    """Track one target with physics; returns the final errors and the first period at which
    the palm was within tolerance (``None`` if never). ``sim``: the scene's (model, data) when
    the controller is not the MuJoCo one (the errors are always the simulated palm's)."""
    model, data = sim if sim is not None else (controller.model, controller.data)
    palm = data.site("palm")
    controller.set_target(position, rotation)
    reached = None
    pos_err = rot_err = float("nan")
    for k in range(n_periods):
        t0 = time.perf_counter()
        controller.step()
        if timings is not None:
            timings.append(time.perf_counter() - t0)
        mujoco.mj_step(model, data, nstep=PHYSICS_STEPS)
        mujoco.mj_kinematics(model, data)
        pos, rot = palm.xpos.copy(), palm.xmat.reshape(3, 3).copy()
        pos_err = float(np.linalg.norm(pos - position))
        rot_err = float(geodesic_angle(rot, rotation))
        if reached is None and pos_err < POS_TOL and rot_err < ROT_TOL:
            reached = k + 1
    return {"pos_err": pos_err, "rot_err": rot_err, "reached": reached}


class SimArm:
    """An :class:`~dextgen_ctrl.pink_controller.ArmInterface` on a scene: reads the arm's
    ``qpos``, writes the arm actuators' ``ctrl`` (the physics is stepped by the caller)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.data = data
        self._qadr = np.array([model.joint(j).qposadr[0] for j in ARM_JOINTS])
        self._act = np.array([model.actuator(a).id for a in ARM_ACTUATORS])
        kp = model.actuator_gainprm[self._act, 0]
        #: the position servos' lag behind a ramp (s): kv / kp
        self.servo_lag = -model.actuator_biasprm[self._act, 2] / kp

    def read_joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    def send_joint_targets(self, q: np.ndarray) -> None:
        self.data.ctrl[self._act] = q


def bench_ik(hand: str, n_targets: int = 200, seed: int = 0, backend: str = "mink") -> dict:
    """Time the controller's ``step`` (``backend``: ``"mink"`` or ``"pink"``) and measure
    tracking with physics.

    For each of ``n_targets`` random reachable palm poses (:func:`sample_palm_target`), the scene
    is reset to its ``home`` keyframe and the controller tracks the target for up to
    :data:`N_PERIODS` control periods, each one ``controller.step()`` followed by
    :data:`PHYSICS_STEPS` physics steps (:func:`track`). Errors are those of the *simulated* palm
    site after the last period; a target counts as reached at the first period after which the
    palm is within :data:`POS_TOL` and :data:`ROT_TOL`.

    ``backend="pink"`` times :class:`~dextgen_ctrl.pink_controller.PinkPalmPoseController` on
    the same targets (same seed): it reads the simulated arm joints and writes the arm ctrl
    through an :class:`~dextgen_ctrl.pink_controller.ArmInterface` on the scene
    (:class:`SimArm`), with the scene servos' ``kv/kp`` as its feed-forward lag."""
    model = load_scene(hand)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)  # (the controllers refuse an arm outside its range)
    controller = sampler = PalmPoseController(model, data, hand)  # (its IK model samples the targets)
    sim = None
    if backend == "pink":
        from dextgen_ctrl.pink_controller import PinkPalmPoseController

        arm = SimArm(model, data)
        controller, sim = PinkPalmPoseController(hand, arm=arm, servo_lag=arm.servo_lag), (model, data)
    elif backend != "mink":
        raise ValueError(f"unknown controller backend {backend!r}; expected mink or pink")
    rng = np.random.default_rng(seed)
    timings: list[float] = []
    pos_errs, rot_errs, steps = [], [], []
    for _ in range(n_targets):
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_forward(model, data)
        sampler.reset()
        if controller is not sampler:
            controller.reset()
        pos, rot = sample_palm_target(rng, sampler)
        r = track(controller, pos, rot, timings=timings, sim=sim)
        pos_errs.append(r["pos_err"])
        rot_errs.append(r["rot_err"])
        steps.append(np.inf if r["reached"] is None else r["reached"])
    t_us = np.array(timings) * 1e6
    steps_arr = np.array(steps, dtype=float)
    return {
        "hand": hand,
        "n_targets": n_targets,
        "seed": seed,
        "step_us_median": float(np.median(t_us)),
        "step_us_p99": float(np.percentile(t_us, 99)),
        "pos_err_mm_p95": float(np.percentile(pos_errs, 95) * 1e3),
        "rot_err_rad_p95": float(np.percentile(rot_errs, 95)),
        "pos_err_mm_max": float(np.max(pos_errs) * 1e3),
        "rot_err_rad_max": float(np.max(rot_errs)),
        "steps_to_converge_median": float(np.median(steps_arr)),
        "converged_fraction": float(np.mean(np.isfinite(steps_arr))),
        "periods_per_target": N_PERIODS,
    }
