"""Scripted grasps in eigengrasp coordinates, for envs whose hand acts through eigengrasps.

With ``eigengrasps=<file>`` / ``n_eigengrasps=k`` the hand part of the env's action is ``k``
eigengrasp weights in ``[-1, 1]``, not one command per actuator. The per-actuator postures of
:mod:`dextgen_ctrl.scripted` do not carry over: the ShadowHand sphere pinch lies outside the
human (ContactPose) eigengrasp space (its opposed thumb needs the thumb's distal joint at one
end of its range; the first 7 real eigengrasps do not move that joint, which stays at the other
end), and its least-squares projection onto the first 7 lifts the sphere rarely.

An :class:`EigenGrasp` is the pick machine's :class:`~dextgen_ctrl.pick_machine.GraspSpec`
(approach, grasp pose, timing, speeds) with the hand's open and closed postures as weights of
one eigengrasp file truncated to ``n_eigengrasps``; :class:`~dextgen_ctrl.scripted_env.EnvPickPolicy`
sends them as the hand action (the close ramps linearly between them, in weight space). The
weights mean something only for the eigengrasps they were found for, so :func:`eigen_grasp_for`
checks the env's hand map against that file and refuses any other.

How the shipped weights were found: :func:`dextgen_ctrl.eigen_grasp_search.search_closed_weights`,
a cross-entropy search over the closed weights and the palm's offsets from the sphere, scored by
episodes of the env's own ``step`` on goals in the air, where the hold counts most (the sphere
still 3 cm up 15 steps after the carry began: a grasp that only scoops the sphere up between the
fingertips drops it by then); see :data:`EIGEN_GRASPS` for what was set by hand after it (``docs/results/shadow_eigen_grasp.md``). Its success and lift rates: ``dextgen scripted --env DextGen/ShadowSphere-v2 --env-kwargs
'{"n_eigengrasps": 7}' --episodes 30 --seed 0 --json``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .hand_maps import EIGENGRASP_DIR, ActuatorMap, load_eigengrasps
from .pick_machine import GraspSpec
from .scripted import env_grasp_spec

__all__ = ["EIGEN_GRASPS", "EigenGrasp", "eigen_grasp_for"]


@dataclass(frozen=True)
class EigenGrasp:
    """How one hand grasps one object when its hand acts through eigengrasps."""

    #: approach, grasp pose, timing and speeds (its per-actuator ``open``/``closed`` are not used)
    spec: GraspSpec
    open: tuple[float, ...]  #: eigengrasp weights of the open hand (pregrasp and descent)
    closed: tuple[float, ...]  #: ... of the closed hand (the end of the close, lift, carry)
    eigengrasp_file: str  #: the file (in ``robots/eigengrasps/``) whose eigengrasps the weights are of
    n_eigengrasps: int  #: ... truncated to this many

    def __post_init__(self) -> None:
        n = self.n_eigengrasps
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"EigenGrasp.n_eigengrasps: expected an integer >= 1, got {n!r}")
        for name in ("open", "closed"):
            w = np.asarray(getattr(self, name), dtype=float)
            if w.shape != (n,):
                raise ValueError(f"EigenGrasp.{name}: expected {n} eigengrasp weights (n_eigengrasps={n}), "
                                 f"got shape {w.shape}")
            if not np.all(np.isfinite(w)) or np.abs(w).max() > 1.0:
                raise ValueError(f"EigenGrasp.{name}: expected finite weights in [-1, 1] (the env's hand "
                                 f"action), got {tuple(float(v) for v in w)}")
        if not isinstance(self.spec, GraspSpec):
            raise ValueError(f"EigenGrasp.spec: expected a GraspSpec, got {type(self.spec).__name__}")

    def check(self, hand_map: ActuatorMap) -> None:
        """Refuse (``ValueError``) a ``hand_map`` whose eigengrasps are not this grasp's (another
        file, another number of them, or per-actuator commands): the weights would command
        another posture there."""
        eg = load_eigengrasps(EIGENGRASP_DIR / self.eigengrasp_file, n_eigengrasps=self.n_eigengrasps)
        want = ActuatorMap.per_actuator(hand_map.low, hand_map.high).with_eigengrasps(eg)
        same = (hand_map.eigengrasps is not None and hand_map.basis.shape == want.basis.shape
                and np.allclose(hand_map.mean, want.mean) and np.allclose(hand_map.basis, want.basis))
        if not same:
            src = (f"{hand_map.eigengrasps.path or 'eigengrasps'} with n_eigengrasps={hand_map.n_inputs}"
                   if hand_map.eigengrasps is not None else "per-actuator commands")
            raise ValueError(f"the scripted eigengrasp grasp's weights are of robots/eigengrasps/"
                             f"{self.eigengrasp_file} with n_eigengrasps={self.n_eigengrasps}; this env's hand "
                             f"acts through {src}")


#: ShadowHand sphere, the shipped real (ContactPose) eigengrasps, first 7: the approach and
#: grasp pose of the env's per-actuator pinch (:data:`dextgen_ctrl.scripted.ENV_GRASPS`: palm
#: nearly facing down, fingers along world -y, the sphere under the index side of the palm). The
#: open weights are the least-squares projection of the per-actuator open hand (the keyframe's),
#: clipped to ``[-1, 1]``. The closed weights and the palm's offsets (``palm_offset``,
#: ``palm_normal_offset``, ``grasp_height``) are the mean of :func:`~dextgen_ctrl.eigen_grasp_search.search_closed_weights` with
#: the hold objective (8 iterations of 10 candidates, 6 high-goal seeds from ``[10**6, 2 * 10**6)``
#: each, ``seed=1``, started from the grasp the lift objective scores best): the palm 1.7 cm lower
#: than that one's; the thumb and index distal phalanges pinch the sphere and it stays 3.0-3.4 cm
#: under the palm through the carry, where the lift-scored grasp lets it sink from 4.4 to 6 cm and
#: fall within ~7 carry steps (``docs/results/shadow_eigen_grasp.md``). Set by hand on top of the
#: search: ``lift_height`` 0.07 m (the sphere sinks ~2 cm in the hand while the palm rises, so a
#: 5 cm palm lift leaves it short of 3 cm before a carry to a goal on the table), and the carry and
#: hold at 0.02 m a period (at the pinch's 0.03 the sphere slides out of the fingers when the carry
#: stops at a high goal).
_SHADOW_SPHERE_EIG7 = EigenGrasp(
    spec=dataclasses.replace(env_grasp_spec("shadow", "sphere"), palm_offset=(-0.076, 0.031),
                             palm_normal_offset=-0.049, grasp_height=-0.029, lift_height=0.07,
                             speeds={**env_grasp_spec("shadow", "sphere").speeds, "carry": 0.02, "hold": 0.02}),
    open=(0.736, -0.073, -0.419, -0.442, 0.213, -0.508, -0.939),
    closed=(-0.086, -0.784, 0.185, 0.163, -0.071, 0.37, 0.195),
    eigengrasp_file="shadow.json", n_eigengrasps=7)

#: The eigengrasp grasps by (hand, object).
EIGEN_GRASPS: dict[tuple[str, str], EigenGrasp] = {("shadow", "sphere"): _SHADOW_SPHERE_EIG7}


def eigen_grasp_for(hand_map: ActuatorMap, hand: str, obj: str) -> EigenGrasp:
    """The :class:`EigenGrasp` of ``(hand, obj)`` for an env whose hand map is ``hand_map``.

    Refused (``ValueError``, naming what there is) where no eigengrasp grasp exists for the
    hand and object, or where ``hand_map``'s eigengrasps are not the ones its weights are of
    (:meth:`EigenGrasp.check`)."""
    g = EIGEN_GRASPS.get((hand, obj))
    if g is None:
        have = ", ".join(f"the {h} hand and the {o} (robots/eigengrasps/{e.eigengrasp_file}, "
                         f"n_eigengrasps={e.n_eigengrasps})" for (h, o), e in EIGEN_GRASPS.items())
        raise ValueError(f"no scripted eigengrasp grasp for the {hand} hand and the {obj}; there is one for {have}")
    g.check(hand_map)
    return g
