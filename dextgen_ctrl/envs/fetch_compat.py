"""Gymnasium-Robotics' Fetch envs on current MuJoCo, for comparison runs through our trainer.

Gymnasium-Robotics' ``mujoco_utils`` tells a joint's width by comparing ``model.jnt_type[i]``
(a numpy integer) with ``mujoco.mjtJoint`` members; MuJoCo >= 3.12 makes that comparison false,
so ``gym.make("FetchPickAndPlace-v4")`` fails an assertion. Importing this module replaces the
four joint accessors of that module with ones that compare integers, and registers the
Gymnasium-Robotics ids. Use it by the module prefix of ``gymnasium.make``::

    dextgen train --env dextgen_ctrl.envs.fetch_compat:FetchPickAndPlace-v4 ...
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["joint_width", "patch"]

_FREE, _BALL = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)


def joint_width(model: mujoco.MjModel, joint_id: int, velocity: bool) -> int:
    """Entries of joint ``joint_id`` in ``qvel`` (``velocity``) or ``qpos``."""
    kind = int(model.jnt_type[joint_id])
    if kind == _FREE:
        return 6 if velocity else 7
    if kind == _BALL:
        return 3 if velocity else 4
    return 1


def _joint(model: mujoco.MjModel, name: str, velocity: bool) -> tuple[int, int]:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid == -1:
        raise KeyError(f"joint {name!r} is not part of the model")
    start = int(model.jnt_dofadr[jid] if velocity else model.jnt_qposadr[jid])
    return start, start + joint_width(model, jid, velocity)


def _setter(velocity: bool):
    def set_joint(model, data, name, value):
        a, b = _joint(model, name, velocity)
        value = np.asarray(value, dtype=np.float64)
        if b - a > 1 and value.shape != (b - a,):
            raise ValueError(f"joint {name!r}: expected {b - a} values, got shape {value.shape}")
        (data.qvel if velocity else data.qpos)[a:b] = value
    return set_joint


def _getter(velocity: bool):
    def get_joint(model, data, name):
        a, b = _joint(model, name, velocity)
        return (data.qvel if velocity else data.qpos)[a:b].copy()
    return get_joint


def patch() -> None:
    """Replace the joint accessors of ``gymnasium_robotics.utils.mujoco_utils`` (idempotent) and
    register the Gymnasium-Robotics ids."""
    import gymnasium as gym
    import gymnasium_robotics
    from gymnasium_robotics.utils import mujoco_utils as mu

    mu.set_joint_qpos, mu.set_joint_qvel = _setter(False), _setter(True)
    mu.get_joint_qpos, mu.get_joint_qvel = _getter(False), _getter(True)
    gym.register_envs(gymnasium_robotics)


patch()
