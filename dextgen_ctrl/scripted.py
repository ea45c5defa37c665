"""Scripted pick-and-place over :class:`~dextgen_ctrl.controller.PalmPoseController`.

:class:`PickAndPlace` runs the state machine of :mod:`dextgen_ctrl.pick_machine` once per
control period (0.04 s): it measures the palm and the object, asks :func:`~dextgen_ctrl.pick_machine.decide`
for a command, moves the controller's palm target toward it at the phase's speed and sends the
hand command. This module also holds the grasps (:data:`GRASPS`: postures, grasp height, palm
orientation and offsets, speeds per hand and object).

Episodes: the object at a random table position (x in [0.4, 0.7], y in [-0.2, 0.2] m) with a
random yaw; the goal on the table or above it (the env's :data:`~dextgen_ctrl.envs.layout.GOAL_IN_AIR_PROB`
and :data:`~dextgen_ctrl.envs.layout.GOAL_HEIGHT_MAX`). Success: object centre within the env's
:data:`~dextgen_ctrl.envs.layout.DISTANCE_THRESHOLD` of the goal at the end (at most ``max_steps``
control periods).

``dextgen scripted --hand H --object O --episodes N --seed S --json [--video out.mp4]`` prints
:func:`evaluate_scripted`'s dictionary.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from .controller import PalmPoseController
from .envs.layout import DISTANCE_THRESHOLD, GOAL_HEIGHT_MAX, GOAL_IN_AIR_PROB
from .hand_maps import HandCommandMap
from .pick_machine import CONTROLLER_RULES, LIFTED_HEIGHT, GraspSpec, PickInput, PickParams, PickState
from .pick_machine import count_failures, decide, failure_reason, finished, postures
from .rotations import rotation_about
from .scene import HAND_PREFIX, N_SUBSTEPS, load_scene, object_info
from .video import make_renderer, write_video

__all__ = [
    "GOAL_TOLERANCE",
    "ENV_GRASPS",
    "GRASPS",
    "Episode",
    "GraspSpec",
    "PickAndPlace",
    "env_grasp_spec",
    "evaluate_scripted",
    "grasp_spec",
    "place_object",
    "run_episode",
    "sample_episode",
]

GOAL_TOLERANCE = DISTANCE_THRESHOLD  #: success: object centre within this distance of the goal (m)
#: Object and goal x, y ranges on the table (m). Wider than the env's (layout.TABLE_CENTER +-
#: layout.OBJECT_RANGE / GOAL_RANGE), which has no constant for this box; the controller-level
#: success rates (docs/results/README.md) are measured on this box.
OBJECT_RANGE = ((0.4, 0.7), (-0.2, 0.2))
PHYSICS_STEPS = N_SUBSTEPS  #: physics steps per control period, as the env's


#: Parallel jaw: lift, carry and hold at the env's full speed (0.05 m per period), which the grip
#: holds since the scene's torque-limited arm and stiff pads (robots/README.md; tests/test_grip.py).
_PJ = GraspSpec(open={"finger_act": 0.04}, closed={"finger_act": 0.0}, grasp_height=0.0,
                speeds={"pregrasp": 0.05, "descend": 0.02, "close": 0.0, "lift": 0.05, "carry": 0.05, "hold": 0.05})
#: slow lift and carry (the ShadowHand pinch's base speeds)
_SLOW = {"pregrasp": 0.05, "descend": 0.02, "close": 0.0, "lift": 0.005, "carry": 0.01, "hold": 0.01}
#: BarrettHand sphere: a squeeze of the lower half of the sphere up against the palm's knuckles.
#:
#: Why not a cage (palm 5 mm above the sphere, fingers flat, closed to prox 1.7, 0.005 m per
#: period): closing from flat, each fingertip sweeps ~10 cm below the flex axis (deepest at prox
#: ~1.05), more than the palm's height allows, so the tips hit the table and stall at prox
#: 0.6-0.8 (the knuckle boxes, which stand 12 mm proud of the palm, also press the sphere into
#: the table with ~150 N). The fingers then wrap the sphere only while the palm rises, so the
#: lift has to creep at 0.005 m per period, and the close takes 20+ periods.
#:
#: The squeeze: the fingers are pre-curled to prox 0.8 on the way down (tips ~9 cm out, ~10 cm
#: below the flex axis), the palm stops 6.6 cm above the sphere centre, where the sweep clears the table,
#: and the fingers are commanded past contact (prox 2.2): the torque-limited servos (5 N m) press
#: the distal links on the lower hemisphere (~30 N at each tip), which lifts the sphere 1.5 cm up
#: against the F1/F2 knuckles and squeezes it there (~80 N on the knuckle boxes). Spread 0.3 rad:
#: F1 and F2 nearly opposite F3 (at 0 the sphere crept sideways out between F1 and F3 in ~25 %
#: of the episodes; at 0.45 and more F3, closer to the palm centre, pushes the sphere out between
#: F1 and F2); the palm 1.5 cm toward F3, so the three fingers reach the sphere together. The grasp
#: holds the lift at 0.03 and the carry at the env's full 0.05 m per period. Goals on the table are
#: approached 2 cm above it (carry_clearance): with the sphere less than 1.1 cm above its rest
#: height the tips under it hit the table, are pushed open and the sphere slides out. Through the
#: env the carry steers by the observed sphere (carry_track_object): the sphere creeps 2-3 cm in
#: the hand during a full-speed carry, which leaves final distances up to 4.1 cm with a fixed
#: offset (2.1 cm tracked). Success rates: ``docs/results/README.md``.
_BARRETT_SPHERE = GraspSpec(open={"spread": 0.3, "f1_prox": 0.8, "f2_prox": 0.8, "f3_prox": 0.8},
                            closed={"spread": 0.3, "f1_prox": 2.2, "f2_prox": 2.2, "f3_prox": 2.2},
                            grasp_height=0.066, palm_offset=(0.0, 0.015), yaw_symmetry=0.0,
                            close_steps=6, close_max_steps=10, carry_clearance=0.02, carry_track_object=True,
                            speeds={"pregrasp": 0.05, "descend": 0.03, "close": 0.0, "lift": 0.03,
                                    "carry": 0.05, "hold": 0.05})
_BARRETT_CYL = GraspSpec(open={"spread": 0.0, "f1_prox": 0.4, "f2_prox": 0.4, "f3_prox": 0.4},
                         closed={"spread": 0.0, "f1_prox": 2.0, "f2_prox": 2.0, "f3_prox": 2.0},
                         grasp_height=0.055, yaw_symmetry=0.0, close_max_steps=8)  # longer squeezing topples it
#: ShadowHand sphere: a thumb-index/middle pinch from above, the palm nearly facing down.
#:
#: Why not a power grasp: palm-down, the thumb tip only reaches 2-3.5 cm along the fingers at
#: grasp depth, so it cannot oppose the fingers around a 7 cm sphere, and curling fingers roll
#: the sphere toward the wrist (nothing stops it there; closing the thumb first as a stop did
#: not help: at kp 1 the thumb lags and sits beside the sphere). Palm vertical beside the sphere
#: (fingers horizontal) pushes it away along the palm normal, and a palm pitched forward puts
#: the wrist bracket on the table before the palm reaches the sphere.
#:
#: What works (found by a local search over pose, offsets, postures and speeds; 96 % over 100
#: episodes, seed 0): fingers horizontal along world -y, thumb up, the palm normal tilted 1.3 rad
#: from horizontal toward the table (nearly palm-down, facing a little forward), approaching
#: along its normal. The sphere centre is placed under the index side of the palm: 8.3 cm out
#: along the fingers, 3.9 cm toward the thumb and 5.3 cm off the palm (then 1.2 cm lower).
#: Closing, the opposed thumb (THJ4 0.63, THJ3 1.22, THJ1 0.52, THJ0 -1.57) presses the sphere
#: (about 5 N) against the index finger (proximal and distal phalanges) and the middle
#: fingertip (J2 0.63, J1 0.81, index abducted 0.12 rad toward the thumb): the sphere is pulled
#: up against the index knuckle, about 6 cm along the fingers and 4 cm off the palm. The ring
#: and little fingers curl tight (J2 0.27, J1 1.57, LFJ4 0.15) and form a wall on the far side,
#: so the sphere cannot roll along the fingers out of the pinch during the carry (without it, the
#: sphere slid toward the little finger and dropped in ~40 % of the episodes). The lift is slow
#: (2 mm per period, ~3 cm before the carry starts) so the pinch settles under the load.
#: Failures left (4 %, 9 % with seed 1): not lifted, where the sphere stays on the thumb side and
#: only the index and thumb tips touch it; that two-point pinch slips on the lift.
_SHADOW_TILT = 1.3
_SHADOW_ROT = rotation_about((1, 0, 0), -_SHADOW_TILT) @ np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
_SHADOW_PINCH = GraspSpec(
    open={},
    closed={**{f"robot0:A_{f}J2": 0.63 for f in ("FF", "MF")},
            **{f"robot0:A_{f}J1": 0.81 for f in ("FF", "MF")},
            **{f"robot0:A_{f}J2": 0.27 for f in ("RF", "LF")},
            **{f"robot0:A_{f}J1": 1.57 for f in ("RF", "LF")},
            "robot0:A_FFJ3": 0.117, "robot0:A_RFJ3": -0.117, "robot0:A_LFJ3": -0.117, "robot0:A_LFJ4": 0.145,
            "robot0:A_THJ4": 0.63, "robot0:A_THJ3": 1.222, "robot0:A_THJ2": 0.0, "robot0:A_THJ1": 0.524,
            "robot0:A_THJ0": -1.571},
    palm_rotation=tuple(tuple(float(v) for v in row) for row in _SHADOW_ROT),
    yaw_symmetry=0.0, yaw_offset=-math.pi / 2, palm_offset=(-0.083, 0.039), palm_normal_offset=-0.053,
    grasp_height=-0.012, approach=(0.0, 0.0, -0.08), close_steps=6,
    speeds={**_SLOW, "lift": 0.002, "carry": 0.011, "hold": 0.011})

#: Grasp of each (hand, object); objects not listed for a hand use the hand's ``default``.
GRASPS: dict[str, dict[str, GraspSpec]] = {
    "parallel_jaw": {"default": _PJ},
    "barrett": {"default": _BARRETT_SPHERE, "cylinder": _BARRETT_CYL, "cube": _BARRETT_CYL},
    "shadow": {"default": _SHADOW_PINCH},
}


#: ShadowHand sphere through the env (:class:`~dextgen_ctrl.scripted_env.EnvPickPolicy`): the same
#: pinch, fitted to the env's 50 steps and its re-anchored command. Why it differs, from the phases
#: per step of :data:`_SHADOW_PINCH` through the env: its close takes 24 periods (kp-1 fingers never
#: read as still, so it runs to ``close_max_steps``) and its lift creeps at 0.002 m per period, so
#: the episode ends in the lift; and a zero translation action holds the *measured* palm, so during
#: the close (speed 0) the contact forces push the palm up 1-3 mm a step (3 cm over the close), away
#: from the sphere. Here: the close keeps servoing to the grasp pose (0.02 m per period), ends after
#: 14 periods, the index and middle fingers are commanded past contact (J2 0.8, J1 1.0 instead of
#: 0.63, 0.81: they press the sphere harder into the thumb, which at 0.63, 0.81 lets go in the first
#: carry periods), a 5 cm lift at 0.01 and the carry at 0.03 m per period. On the controller it
#: does worse (the harder squeeze), so the controller-level script keeps :data:`_SHADOW_PINCH`.
#: Success rates: ``docs/results/README.md``.
_SHADOW_PINCH_ENV = replace(
    _SHADOW_PINCH,
    closed={**_SHADOW_PINCH.closed, "robot0:A_FFJ2": 0.8, "robot0:A_MFJ2": 0.8,
            "robot0:A_FFJ1": 1.0, "robot0:A_MFJ1": 1.0},
    close_max_steps=14, lift_height=0.05,
    speeds={**_SHADOW_PINCH.speeds, "close": 0.02, "lift": 0.01, "carry": 0.03, "hold": 0.03})

#: Grasps of the env-level script where it differs from :data:`GRASPS` (same lookup rules).
ENV_GRASPS: dict[str, dict[str, GraspSpec]] = {
    "shadow": {"default": _SHADOW_PINCH_ENV},
}


def grasp_spec(hand: str, obj: str) -> GraspSpec:
    """The grasp of the controller-level script for ``hand`` and ``obj``: :data:`GRASPS`, the
    hand's ``default`` where the object has none of its own."""
    table = GRASPS[hand]
    return table.get(obj, table["default"])


def env_grasp_spec(hand: str, obj: str) -> GraspSpec:
    """The grasp :class:`~dextgen_ctrl.scripted_env.EnvPickPolicy` uses: :data:`ENV_GRASPS`,
    else :func:`grasp_spec`."""
    table = ENV_GRASPS.get(hand, {})
    spec = table.get(obj, table.get("default"))
    return spec if spec is not None else grasp_spec(hand, obj)


@dataclass(frozen=True)
class Episode:
    """Initial object pose and goal of one episode."""

    object_pos: np.ndarray  #: (3,) m
    object_yaw: float  #: rad
    goal: np.ndarray  #: (3,) m, the object centre's goal


def sample_episode(rng: np.random.Generator, rest_height: float) -> Episode:
    """Object uniform on :data:`OBJECT_RANGE` with a uniform yaw; goal xy on the same range,
    on the table or (probability ``GOAL_IN_AIR_PROB``) up to ``GOAL_HEIGHT_MAX`` above the rest height."""
    (x0, x1), (y0, y1) = OBJECT_RANGE
    obj = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), rest_height])
    yaw = float(rng.uniform(-math.pi, math.pi))
    goal = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), rest_height])
    if rng.uniform() >= 1.0 - GOAL_IN_AIR_PROB:
        goal[2] += rng.uniform(0.0, GOAL_HEIGHT_MAX)
    return Episode(obj, yaw, goal)


class PickAndPlace:
    """The state machine on the controller. Call :meth:`act` once per control period, then step
    the physics."""

    def __init__(self, controller: PalmPoseController, hand_map: HandCommandMap, spec: GraspSpec,
                 goal: np.ndarray, object_body: str = "object") -> None:
        self.controller, self.hand_map, self.spec = controller, hand_map, spec
        self.goal = np.asarray(goal, dtype=float)
        data, model = controller.data, controller.model
        self._obj = data.body(object_body)
        opened, closed = postures(spec, hand_map.names, data.ctrl[hand_map.actuator_ids])
        # The hand's palm-down orientation at yaw 0: its home palm frame (palm z straight down).
        self._cmd, rot_home = controller.tracked_pose
        down = rot_home if spec.palm_rotation is None else np.asarray(spec.palm_rotation, dtype=float)
        self.params = PickParams(spec, CONTROLLER_RULES, down, opened, closed)
        self.state = PickState()
        self._hand_dofs = np.array([model.jnt_dofadr[j] for j in range(model.njnt)
                                    if model.joint(j).name.startswith(HAND_PREFIX)], dtype=int)
        self.max_object_height = float(self._obj.xpos[2])

    @property
    def phase(self) -> str:
        return self.state.phase

    def act(self) -> None:
        """Decide this period's palm target and hand command, then run the controller."""
        c = self.controller
        obj = self._obj.xpos.copy()
        self.max_object_height = max(self.max_object_height, float(obj[2]))
        palm, _ = c.palm_pose()
        q = self._obj.xquat
        yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        speed = float(np.abs(c.data.qvel[self._hand_dofs]).max()) if len(self._hand_dofs) else 0.0
        self.state, cmd = decide(self.state, PickInput(palm, obj, self.goal, yaw, speed), self.params)
        # the commanded palm position moves toward the phase's target at the phase's speed
        step = cmd.target - self._cmd
        dist = float(np.linalg.norm(step))
        self._cmd = cmd.target.copy() if dist <= cmd.speed else self._cmd + step * (cmd.speed / dist)
        c.set_target(self._cmd, cmd.rotation)
        c.step()
        self.hand_map.apply(c.data, self.hand_map.from_ctrl(cmd.hand))

    @property
    def done(self) -> bool:
        return finished(self.state, self.params.rules)


def place_object(model: mujoco.MjModel, data: mujoco.MjData, ep: Episode) -> None:
    """Put the scene's free ``object`` at the episode's start: position ``ep.object_pos``, yaw
    ``ep.object_yaw`` about world z, at rest. Sets ``data.qpos`` and ``data.qvel`` only; call
    :func:`mujoco.mj_forward` before reading poses."""
    adr = model.joint("object_joint").qposadr[0]
    data.qpos[adr:adr + 3] = ep.object_pos
    data.qpos[adr + 3:adr + 7] = [math.cos(ep.object_yaw / 2), 0.0, 0.0, math.sin(ep.object_yaw / 2)]
    dadr = model.joint("object_joint").dofadr[0]
    data.qvel[dadr:dadr + 6] = 0.0


def run_episode(model: mujoco.MjModel, data: mujoco.MjData, controller: PalmPoseController,
                hand_map: HandCommandMap, spec: GraspSpec, ep: Episode, max_steps: int = 150,
                renderer: mujoco.Renderer | None = None, camera: str = "front",
                frames: list | None = None) -> dict:
    """One scripted episode from the home keyframe; returns its outcome."""
    mujoco.mj_resetDataKeyframe(model, data, 0)
    place_object(model, data, ep)
    mujoco.mj_forward(model, data)
    controller.reset()
    machine = PickAndPlace(controller, hand_map, spec, ep.goal)
    obj = data.body("object")
    lifted = False
    rest = float(ep.object_pos[2])
    steps = 0
    for steps in range(1, max_steps + 1):
        machine.act()
        mujoco.mj_step(model, data, nstep=PHYSICS_STEPS)
        if not np.all(np.isfinite(data.qpos)):
            return {"success": False, "reason": "unstable", "steps": steps, "final_distance": float("nan")}
        lifted = lifted or obj.xpos[2] > rest + LIFTED_HEIGHT
        if renderer is not None and frames is not None:
            renderer.update_scene(data, camera=camera)
            frames.append(renderer.render().copy())
        if machine.done:
            break
    dist = float(np.linalg.norm(obj.xpos - ep.goal))
    success = dist < GOAL_TOLERANCE
    reason = None if success else failure_reason(machine.phase, lifted, float(obj.xpos[2]), rest,
                                                 float(ep.goal[2]), GOAL_TOLERANCE)
    return {"success": bool(success), "reason": reason, "steps": steps, "final_distance": dist,
            "phase": machine.phase}


def _episode_range(episodes: int, progress: bool, desc: str):
    """``range(episodes)``; with ``progress`` behind a tqdm bar ``desc`` on stderr, gone when done."""
    if not progress:
        return range(episodes)
    from tqdm import tqdm

    return tqdm(range(episodes), desc=desc, file=sys.stderr, leave=False)


def evaluate_scripted(hand: str, obj: str, episodes: int, seed: int, video: str | None = None,
                      max_steps: int = 150, progress: bool = True, *, camera: str = "front",
                      video_episodes: int = 5) -> dict:
    """Run ``episodes`` seeded scripted pick-and-place episodes; returns the statistics.

    With ``video`` (a path ending in .mp4), the first ``video_episodes`` episodes are recorded
    from ``camera`` ("front" or "close"), one frame per control period (25 fps).
    """
    model = load_scene(hand, obj)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    controller = PalmPoseController(model, data, hand)
    hand_map = HandCommandMap(model)
    spec = grasp_spec(hand, obj)
    rng = np.random.default_rng(seed)
    rest = object_info(obj, hand).half_height
    renderer = make_renderer(model, 480, 640) if video else None
    frames: list = []
    results = []
    for i in _episode_range(episodes, progress, f"scripted {hand}/{obj}"):
        ep = sample_episode(rng, rest)
        rec = renderer is not None and i < video_episodes
        results.append(run_episode(model, data, controller, hand_map, spec, ep, max_steps,
                                   renderer if rec else None, camera, frames if rec else None))
    if renderer is not None:
        renderer.close()
        write_video(Path(video), frames, fps=1.0 / (PHYSICS_STEPS * model.opt.timestep))
    failures = count_failures(results)
    dists = np.array([r["final_distance"] for r in results])
    out = {
        "success_rate": float(np.mean([r["success"] for r in results])) if results else 0.0,
        "episodes": episodes,
        "hand": hand,
        "object": obj,
        "seed": seed,
        "max_steps": max_steps,
        "mean_final_distance": float(np.nanmean(dists)) if results else float("nan"),
        "mean_steps": float(np.mean([r["steps"] for r in results])) if results else 0.0,
        "failures": failures,
    }
    if video:
        out["video"] = video
    return out
