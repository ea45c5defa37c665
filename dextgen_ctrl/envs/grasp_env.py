"""The grasping tasks of Dext-Gen as Gymnasium goal-conditioned environments.

:class:`GraspEnv` follows the contract of Gymnasium-Robotics' Fetch envs (``GoalEnv``): a Dict
observation with ``observation``, ``achieved_goal`` and ``desired_goal``, a sparse reward
``0`` / ``-1``, a vectorised :meth:`GraspEnv.compute_reward` and ``info["is_success"]``.
It does not import ``gymnasium_robotics`` (slow to import); it subclasses :class:`gymnasium.Env`
and has the same three ``compute_*`` methods.

One step (0.04 s): the action sets the commanded palm pose relative to the *measured* palm (see
:mod:`.layout` for the exact action and observation layouts, why the command is re-anchored
each step, and every sampling box), the
:class:`~dextgen_ctrl.controller.PalmPoseController` turns it into arm joint targets by
differential IK, the hand command goes to the hand actuators, and the physics runs 20 steps of
0.002 s holding both. There is no mocap: the real arm moves the hand.

Tasks (``DextGen/<Hand><Object>[Orient]-v2`` and ``DextGen/<Hand>Reach[Orient]-v2``):

* grasp: bring the object to the goal position (Orient: and orientation); the action commands
  the palm orientation on every grasp task, as in the paper;
* Reach: bring the palm to the goal position (Orient: and orientation); no object in the scene,
  no hand part in the action (the hand stays open).

Reward: ``0`` when ``|achieved - desired| < 0.05 m`` (and, on Orient tasks, the geodesic angle
between the two orientations ``< angle_threshold``), else ``-1``. ``angle_threshold`` is a
settable attribute (default ``pi``, i.e. any orientation) for the paper's curriculum; it is
reported in ``info["angle_threshold"]`` on Orient tasks and used by :meth:`compute_reward`.

Reset (the start state, the goal, ``options["goal"]``, the grasped start): :mod:`.episode_start`.

Faults: a NaN or inf action raises ``ValueError`` naming the entry; a wrong shape raises
``ValueError``. A physics blow-up (MuJoCo's bad-state auto-reset, a warning counter going
up, a controller failure or a non-finite state) ends the episode: ``truncated=True`` with
``info["physics_error"]`` (a message) and the last finite observation, never an exception.
Stepping again before ``reset`` keeps returning that.
"""

from __future__ import annotations

import copy
import hashlib
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from .. import rotations
from ..controller import MIN_PALM_HEIGHT, ControllerParams, PalmPoseController
from ..hand_maps import default_eigengrasp_file, hand_actuator_map
from ..scene import HAND_PREFIX, N_SUBSTEPS, hand_info, load_scene, object_info
from . import default_start_policy
from . import episode_start as S
from . import layout as L
from . import step_kernel as K
from .episode_start import START_GRASP_MAX_STEPS, StartPolicy  # noqa: F401 (also importable from here)

__all__ = ["GraspEnv", "StartPolicy", "default_eigengrasp_file"]

_WATCHED_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                     mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_CONTACTFULL,
                     mujoco.mjtWarning.mjWARN_CNSTRFULL)


@lru_cache(maxsize=None)
def _scene(hand: str, obj: str | None) -> mujoco.MjModel:
    return load_scene(hand, obj)


def _model(hand: str, obj: str | None) -> mujoco.MjModel:
    """A private copy of the (cached) compiled scene."""
    return copy.copy(_scene(hand, obj))


# --------------------------------------------------------------------------- the env


class GraspEnv(gym.Env):
    """Panda + hand; grasp-and-place (or Reach) to a goal position [and orientation].

    Args:
        hand: ``parallel_jaw``, ``barrett`` or ``shadow``.
        object: ``cube``, ``sphere``, ``cylinder``, ``mesh``; ``None`` for the Reach task.
        orient: the goal includes an orientation (the Orient tasks).
        orientation_repr: ``"6d"`` (default), ``"euler"``, ``"quat"`` or ``"axisangle"``: the
            orientation part of the action (:mod:`.orientation`: the maps, and why a zero
            quaternion holds the palm's orientation).
        orientation_control: whether the action commands the palm orientation. Default
            (``None``): on every grasp task and on Reach Orient tasks; ``False`` holds the
            palm facing down (its home orientation) with no orientation part in the action
            (the fixed-palm ablation).
        eigengrasps: path of an eigengrasp file (``robots/eigengrasps/<hand>.json`` format,
            :mod:`dextgen_ctrl.hand_maps`); with it the hand action is ``n_eigengrasps``
            weights (``-1..1``, scaled by the file's ``scale``). ``None``: one entry per hand
            actuator (``-1`` = the lower, ``+1`` = the upper ctrl limit), unless
            ``n_eigengrasps`` is given: then the default file ``robots/eigengrasps/<hand>.json``
            is used (the paper's ShadowHand setting; the parallel jaw and Barrett have files too).
        n_eigengrasps: how many eigengrasps of the file (default: all of them).
        object_yaw_range: the object starts turned about the vertical by a yaw uniform in
            ``+-this`` (rad, ``0..pi``) from its rest orientation, the one Orient goals turn.
            Default ``pi`` (any yaw). The authors' Orient envs use ``0.05``: the relabelled
            goals' orientation then stays near the rest one until the policy turns the object.
        start_grasped: the probability (``0..1``, default ``0``) that an episode starts with the
            object already grasped and lifted: :meth:`reset` runs the policy of ``start_policy``
            (through this env's own steps, not counted in the episode) until it starts to carry.
            An exploration aid for training, not the task: the HER paper's pick-and-place
            started half of its training episodes from a grasped state. Grasp tasks only.
        start_policy: ``start_policy(env)`` makes the grasp of ``start_grasped`` (a
            :class:`StartPolicy`), called once at construction when ``start_grasped > 0``; a
            ``ValueError`` it raises is refused as ``start_grasped: ...``. Default (``None``):
            the one ``import dextgen_ctrl`` installs (:func:`.set_default_start_policy`), the
            env's scripted grasp :func:`dextgen_ctrl.grasped_start.scripted_start_policy` (a hand
            that acts through eigengrasps needs a scripted grasp in their weights). The env
            takes it as an argument so that it imports no policy.
        render_mode: ``None`` or ``"rgb_array"`` (offscreen, camera ``camera``).
        width, height, camera: of the rendered images.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, hand: str, object: str | None = None, orient: bool = False, *,  # noqa: A002
                 orientation_repr: str = "6d", orientation_control: bool | None = None,
                 eigengrasps: str | Path | None = None, n_eigengrasps: int | None = None,
                 object_yaw_range: float = np.pi, start_grasped: float = 0.0,
                 start_policy: Callable[[GraspEnv], StartPolicy] | None = None,
                 render_mode: str | None = None, width: int = 640,
                 height: int = 480, camera: str = "front") -> None:
        _check_arguments(hand, object, bool(orient), orientation_repr, render_mode, eigengrasps, n_eigengrasps)
        self.object_yaw_range = S.check_yaw_range(object_yaw_range, object is None)
        self.start_grasped = S.check_start_grasped(start_grasped, object is None)
        if start_policy is not None and not callable(start_policy):
            raise ValueError(f"start_policy: expected a callable env -> policy (or None), got {start_policy!r}")
        self.task = L.TaskSpec(hand, object, bool(orient))
        self.hand, self.object_name, self.orient = hand, object, bool(orient)
        self.reach = object is None
        self.orientation_repr = orientation_repr
        default_rot = self.orient or not self.reach
        self.orientation_control = default_rot if orientation_control is None else bool(orientation_control)
        self.render_mode = render_mode
        self._width, self._height, self._camera = int(width), int(height), camera
        self._renderer = None
        hand_joints = self._index_model()
        # Hand command: normalised per-actuator commands or eigengrasp weights -> ctrl.
        self._hand_map = None if self.reach else hand_actuator_map(self.model, hand, eigengrasps, n_eigengrasps)
        n_hand = 0 if self._hand_map is None else self._hand_map.n_inputs
        self.n_eigengrasps = None if self._hand_map is None or self._hand_map.eigengrasps is None else n_hand
        self._make_spaces(len(hand_joints), n_hand)
        self._action_bounds()
        self._allocate()
        self._make_controller()
        self._pack_step_constants(hand_joints)
        self.start_policy = start_policy if start_policy is not None else default_start_policy()
        self._start_script = S.make_start_script(self.start_policy, self) if self.start_grasped else None

    # ------------------------------------------------------------------ set-up steps

    def _index_model(self) -> list[int]:
        """The env's own copy of the scene and its data, and the ids that reset and step use:
        the palm site, the arm joints (and the start's arm IK, :class:`.episode_start.ArmIK`),
        the hand actuators and, on grasp tasks, the object. Returns the hand's hinge and slide
        joints (observed)."""
        self.model = m = _model(self.hand, self.object_name)
        self.data = mujoco.MjData(m)
        self._dt = m.opt.timestep
        self._key = m.key("home").id
        self._palm = m.site("palm").id
        self._arm_ik = S.ArmIK(m, self.data, self._palm)
        self._arm_qadr = self._arm_ik.qadr
        hand_j = [j for j in range(m.njnt) if m.joint(j).name.startswith(HAND_PREFIX)
                  and int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))]
        self._hand_act = [a for a in range(m.nu) if m.actuator(a).name.startswith(HAND_PREFIX)]
        self.hand_actuators = tuple(m.actuator(a).name[len(HAND_PREFIX):] for a in self._hand_act)
        if not self.reach:
            self._obj_body = m.body("object").id
            jid = m.joint("object_joint").id
            self._obj_qadr = int(m.jnt_qposadr[jid])
            self._obj_rest_z = object_info(self.object_name, self.hand).half_height
        return hand_j

    def _make_spaces(self, n_hand_joints: int, n_hand: int) -> None:
        """The action, observation and goal layouts (:mod:`.layout`) and the Gymnasium spaces of
        their sizes; the goal and its thresholds packed for the compiled observation
        (:data:`.step_kernel.GPL`)."""
        self.action_layout = L.action_layout(self.orientation_control, self.orientation_repr, n_hand)
        self.observation_layout = L.observation_layout(n_hand_joints, not self.reach)
        self.goal_layout = L.goal_layout(self.orient)
        self.orientation_obs_indices = L.slices_to_indices(
            self.observation_layout, ("palm_rot6d", "object_rot6d", "object_rel_rot6d"))
        self.goal_orientation_indices = L.slices_to_indices(self.goal_layout, ("rot6d",))
        self._gp = np.zeros(K.GPL.SIZE)
        K.GPL.fill(self._gp, DISTANCE=L.DISTANCE_THRESHOLD, ANGLE=np.pi)
        n_goal = _size(self.goal_layout)
        self.action_space = spaces.Box(-1.0, 1.0, (_size(self.action_layout),), np.float32)
        box = lambda n: spaces.Box(-np.inf, np.inf, (n,), np.float64)  # noqa: E731
        self.observation_space = spaces.Dict({"observation": box(_size(self.observation_layout)),
                                              "achieved_goal": box(n_goal), "desired_goal": box(n_goal)})

    def _action_bounds(self) -> None:
        """The workspace the commanded palm position is clipped to (its z floor: the
        controller's minimum palm height of the hand), and where the orientation and hand
        parts of the action start."""
        self.workspace = L.WORKSPACE.copy()
        self.workspace[2, 0] = max(self.workspace[2, 0], MIN_PALM_HEIGHT[self.hand])
        self._ws_lo, self._ws_hi = self.workspace[:, 0].copy(), self.workspace[:, 1].copy()
        rot = self.action_layout.get("orientation")
        self._rot_start = 0 if rot is None else rot.start
        self._has_rot = rot is not None
        self._a_hand = self.action_layout.get("hand")

    def _allocate(self) -> None:
        """Preallocated buffers of reset and step: two observations and achieved goals (the
        next one is observed into the spare, kept only when finite), the goal and its rotation
        as views into the packed goal, the commanded rotation, the episode's fault state."""
        n_obs, n_goal = _size(self.observation_layout), _size(self.goal_layout)
        self._obs, self._obs_new = np.zeros(n_obs), np.zeros(n_obs)
        self._ag, self._ag_new = np.zeros(n_goal), np.zeros(n_goal)
        self._last_reward = -1.0
        self._goal = self._gp[K.GPL.GOAL][:n_goal]
        self._goal_mat = self._gp[K.GPL.GOAL_MAT].reshape(3, 3)
        self._goal_mat[:] = np.eye(3)
        self._target_rot = np.eye(3)
        self._act_shape = (_size(self.action_layout),)
        self._dead: str | None = None  # physics error message of this episode
        self._warn0 = 0
        self._t_next = 0.0

    def _make_controller(self) -> None:
        """The home palm orientation (facing down, from the keyframe) and the palm-pose
        controller. The action writes the commanded palm pose straight into the controller's
        buffers (the workspace keeps the position above its minimum palm height)."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        mujoco.mj_forward(m, d)
        self.home_rotation = d.site_xmat[self._palm].reshape(3, 3).copy()
        self._target_rot[:] = self.home_rotation
        self.controller = PalmPoseController(m, d, self.hand, ControllerParams(posture_cost=L.POSTURE_COST))
        self._target_pos, self._target_quat = self.controller.command_buffers()

    def _pack_step_constants(self, hand_joints: list[int]) -> None:
        """The constants of the compiled step (:mod:`.step_kernel`): the action's scales, parts
        and hand map, the observed bodies and joints, the data arrays the observation reads
        (MjData's arrays are views that stay valid) and the watched warning counters."""
        K.warm_up()
        m, d, hm = self.model, self.data, self._hand_map
        rot = self.action_layout.get("orientation")
        rot_len = 0 if rot is None else rot.stop - rot.start
        hs = -1 if hm is None else self._a_hand.start
        self._ai, self._af, self._hm = K.action_params(L.ACTION_SCALE, self._ws_lo, self._ws_hi, self._rot_start,
                                                       rot_len, hs, hm, self._hand_act if hm is not None else [],
                                                       self.orientation_repr)
        self._oi = K.observe_params(m.body_rootid, self._palm, int(m.site_bodyid[self._palm]),
                                    -1 if self.reach else self._obj_body, self.orient, m.jnt_qposadr[hand_joints])
        self._obs_src = (d.site_xpos, d.site_xmat, d.xpos, d.xmat, d.qpos, d.cvel, d.subtree_com)
        self._warn_stats = tuple(d.warning[i] for i in _WATCHED_WARNINGS)  # live views

    # ------------------------------------------------------------------ Gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        self._dead = None

        palm_pos = S.sample_palm_start(rng, self.hand, self.reach)
        q_arm = self._arm_ik(palm_pos, self.home_rotation)
        d.qpos[self._arm_qadr] = q_arm  # (the controller's reset places it again and forwards)
        obj_xy = None
        if not self.reach:
            obj_xy = S.place_object(rng, d.qpos, self._obj_qadr, palm_pos[:2], self._obj_rest_z,
                                    self.object_yaw_range)
        S.sample_goal(rng, self._goal, self._goal_mat, self.orient, self.home_rotation, obj_xy,
                      0.0 if self.reach else self._obj_rest_z)
        if options and options.get("goal") is not None:
            S.set_goal(self._goal, self._goal_mat, self.orient, np.asarray(options["goal"], dtype=np.float64))

        self.controller.reset(q_arm)  # arm qpos, zero arm qvel, mj_forward, arm ctrl
        self._target_rot[:] = self.home_rotation
        self.controller.set_target(d.site_xpos[self._palm], self._target_rot)  # (into the command buffers)
        self._warn0 = self._warnings()
        self._t_next = d.time
        r = self._observe()
        if self.start_grasped and rng.uniform() < self.start_grasped:
            r = S.run_start_policy(self.step, self._start_script, self._obs_dict(), self._last_reward)
        info: dict[str, Any] = {"is_success": float(r == 0.0)}
        if self.orient:
            info["angle_threshold"] = self.angle_threshold
        return self._obs_dict(), info

    def step(self, action):
        a = np.asarray(action)
        if a.dtype != np.float32 and a.dtype != np.float64:
            a = a.astype(np.float64)
        if a.shape != self._act_shape:
            raise ValueError(f"action: expected shape {self._act_shape}, got {a.shape}")
        if self._dead is not None:
            if not np.isfinite(a).all():
                raise ValueError(self._bad_action_message(a))
            return self._error_return(self._dead)
        m, d = self.model, self.data
        # Markov: the command starts from the measured palm (see layout), as the authors' mocap.
        self._target_pos[:] = d.site_xpos[self._palm]
        self.controller.anchor_to_palm()
        status = K.apply_action(a, self._ai, self._af, self._hm, self._target_pos, self._target_rot,
                                self._target_quat, d.ctrl)  # (the target: the controller's buffers)
        if status:
            if status == K.ACTION_NOT_FINITE:
                raise ValueError(self._bad_action_message(a))
            if status == K.ACTION_ZERO_QUAT:  # a zero quaternion commands nothing: the palm holds
                self._target_rot[:] = d.site_xmat[self._palm].reshape(3, 3)
            else:  # degenerate 6D: rotations.gram_schmidt's documented fallback
                v = np.clip(a[self._rot_start:self._rot_start + 6].astype(np.float64), -1.0, 1.0)
                self._target_rot[:] = rotations.gram_schmidt(v[:3], v[3:])
            mujoco.mju_mat2Quat(self._target_quat, self._target_rot.reshape(9))
        if self._has_rot:  # the palm turns part of the way toward the action's orientation
            K.blend_orientation(d.site_xmat[self._palm], self._target_quat, L.ORIENTATION_GAIN)

        try:
            self.controller.step()
            mujoco.mj_step(m, d, nstep=N_SUBSTEPS)
        except Exception as e:  # noqa: BLE001 - a controller or physics failure ends the episode
            return self._error_return(f"{type(e).__name__}: {e}")
        self._t_next += N_SUBSTEPS * self._dt
        if abs(d.time - self._t_next) > 1e-9:  # MuJoCo reset the data after a bad state
            return self._error_return(self._warning_message())
        if self._warnings() != self._warn0:
            return self._error_return(self._warning_message())

        r = self._observe()
        if r != r:  # NaN: the state is not finite
            return self._error_return("non-finite state")
        info = {"is_success": float(r == 0.0)}
        if self.orient:
            info["angle_threshold"] = self.angle_threshold
        return self._obs_dict(), r, False, False, info

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Sparse reward, vectorised over any leading batch shape: ``0.0`` where the goal is
        reached, else ``-1.0`` (float64). Uses the env's current ``angle_threshold``; ``info``
        is ignored (HER may pass anything)."""
        ag = np.asarray(achieved_goal, dtype=np.float64)
        g = np.asarray(desired_goal, dtype=np.float64)
        diff = ag[..., :3] - g[..., :3]
        ok = np.sqrt(np.sum(diff * diff, axis=-1)) < self.distance_threshold
        if self.orient:  # (gram_schmidt, the tolerant form: a batch from a replay buffer never raises)
            ang = rotations.geodesic_angle(rotations.gram_schmidt(ag[..., 3:6], ag[..., 6:9]),
                                           rotations.gram_schmidt(g[..., 3:6], g[..., 6:9]))
            ok &= ang < self.angle_threshold
        return np.where(ok, 0.0, -1.0)

    def compute_terminated(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Never terminates (as the Fetch tasks): episodes end by the 50-step time limit."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Truncation comes from the time limit (and physics errors), not from the goals."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from ..video import make_renderer

            self._renderer = make_renderer(self.model, self._height, self._width)
        self._renderer.update_scene(self.data, camera=self._camera)
        self._draw_goal(self._renderer.scene)
        return self._renderer.render()

    def _draw_goal(self, scene: mujoco.MjvScene) -> None:
        """The goal as a translucent green sphere of the success radius (drawn, not simulated);
        on Orient tasks with a short bar along the goal orientation's x axis."""
        markers = [(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([self.distance_threshold, 0, 0]), self._goal[:3],
                    np.eye(3))]
        if self.orient:
            rot = self._goal_mat  # (the desired orientation, kept with the goal)
            # A capsule's axis is its local z: turn z onto the goal frame's x axis.
            bar = rot @ np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
            markers.append((mujoco.mjtGeom.mjGEOM_CAPSULE, np.array([0.006, 0.05, 0]),
                            self._goal[:3] + 0.05 * rot[:, 0], bar))
        for kind, size, pos, mat in markers:
            if scene.ngeom >= scene.maxgeom:
                return
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], kind, size, pos, mat.ravel(),
                                np.array([0.1, 0.85, 0.2, 0.35], dtype=np.float32))
            scene.ngeom += 1

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers

    @property
    def angle_threshold(self) -> float:
        """Orient tasks: the largest geodesic angle (rad) between the achieved and the desired
        orientation that counts as reached (default ``pi``: any); settable (the curriculum)."""
        return float(self._gp[K.GPL.ANGLE])

    @angle_threshold.setter
    def angle_threshold(self, value: float) -> None:
        self._gp[K.GPL.ANGLE] = _positive("angle_threshold", value, "angle (rad)")

    @property
    def distance_threshold(self) -> float:
        """The largest distance (m) between the achieved and the desired position that counts as
        reached (default ``layout.DISTANCE_THRESHOLD``); settable."""
        return float(self._gp[K.GPL.DISTANCE])

    @distance_threshold.setter
    def distance_threshold(self, value: float) -> None:
        self._gp[K.GPL.DISTANCE] = _positive("distance_threshold", value, "distance (m)")

    @property
    def action_digest(self) -> str | None:
        """A digest (sha256) of what the hand action means: the hand map's limits, mean and basis
        (the eigengrasps, where the hand acts through them). A policy stores it, and evaluating
        or resuming it on an env whose digest differs (an eigengrasp file edited since, or a
        relative path that now resolves to another file) is refused. ``None`` on Reach tasks."""
        hm = self._hand_map
        if hm is None:
            return None
        h = hashlib.sha256()
        for a in (hm.low, hm.high, hm.mean, hm.basis):
            h.update(np.ascontiguousarray(a, np.float64).tobytes())
        return h.hexdigest()

    @property
    def dt(self) -> float:
        """The duration of one env step (s): ``N_SUBSTEPS`` physics steps."""
        return N_SUBSTEPS * self._dt

    @property
    def object_height_index(self) -> int | None:
        """The entry of ``achieved_goal`` that is the object's height (``None`` on Reach tasks,
        whose goal is the palm's): the trainer and ``dextgen eval`` split success by goal height
        and count lifts with it (:mod:`policies.grasp_metrics`)."""
        return None if self.reach else 2

    @property
    def palm_target(self) -> np.ndarray:
        """The commanded palm position of the last step: the measured palm then plus the
        translation action (a copy)."""
        return self._target_pos.copy()

    @property
    def goal(self) -> np.ndarray:
        """The desired goal (a copy)."""
        return self._goal.copy()

    def _obs_dict(self) -> dict[str, np.ndarray]:
        return {"observation": self._obs.copy(), "achieved_goal": self._ag.copy(), "desired_goal": self._goal.copy()}

    def _observe(self) -> float:
        """Observe (see :func:`.step_kernel.observe`: all quantities from the same kinematics
        pass) into spare buffers; when finite they become the observation and achieved goal
        and the step reward is returned, else the last finite ones stay and NaN is returned."""
        r = K.observe(*self._obs_src, self._oi, self._gp, self._obs_new, self._ag_new)
        if r == r:
            self._obs, self._obs_new = self._obs_new, self._obs
            self._ag, self._ag_new = self._ag_new, self._ag
            self._last_reward = r
        return r

    def _warnings(self) -> int:
        a, b, c, e, f = self._warn_stats
        return a.number + b.number + c.number + e.number + f.number

    def _warning_message(self) -> str:
        w = self.data.warning
        parts = [f"{mujoco.mjtWarning(i).name} x{w[i].number}" for i in _WATCHED_WARNINGS if w[i].number]
        return "MuJoCo physics error" + (f" ({', '.join(parts)})" if parts else " (state reset by MuJoCo)")

    def _error_return(self, message: str):
        self._dead = message
        r = self._last_reward  # of the last finite observation, which is returned
        info: dict[str, Any] = {"is_success": float(r == 0.0), "physics_error": message}
        if self.orient:
            info["angle_threshold"] = self.angle_threshold
        return self._obs_dict(), r, False, True, info

    def _bad_action_message(self, a: np.ndarray) -> str:
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        part = next(f"{k}[{i - s.start}]" for k, s in self.action_layout.items() if s.start <= i < s.stop)
        return f"action[{i}] ({part}) is {a[i]}: actions must be finite numbers in [-1, 1]"


def _check_arguments(hand: str, obj: str | None, orient: bool, orientation_repr: str, render_mode: str | None,
                     eigengrasps: str | Path | None, n_eigengrasps: int | None) -> None:
    """A clear error for an unknown hand or object, a bad ``orientation_repr`` or
    ``render_mode``, and for a hand command asked of a Reach task (which has none)."""
    hand_info(hand)
    if obj is not None:
        object_info(obj, hand)
    L.check_orientation_repr(orientation_repr)
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
    if n_eigengrasps is not None and (isinstance(n_eigengrasps, bool)  # (an int to Python: True would be 1)
                                      or not isinstance(n_eigengrasps, (int, np.integer)) or n_eigengrasps < 1):
        raise ValueError(f"n_eigengrasps: expected None or an integer >= 1, got {n_eigengrasps!r}")
    if obj is None and (eigengrasps is not None or n_eigengrasps is not None):
        given = " and ".join(k for k, v in (("eigengrasps", eigengrasps), ("n_eigengrasps", n_eigengrasps))
                             if v is not None)
        raise ValueError(f"{L.env_id(hand, None, orient)}: a Reach task has no hand command: {given} "
                         f"do not apply (they are for the grasp tasks)")


def _size(layout: dict[str, slice]) -> int:
    """The length of the vector a layout (name -> slice) describes."""
    return max(s.stop for s in layout.values())


def _positive(name: str, value: float, what: str) -> float:
    value = float(value)
    if not value > 0.0:
        raise ValueError(f"{name} must be a positive {what}, got {value}")
    return value
