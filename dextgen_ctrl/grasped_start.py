"""The default start policy of the envs' ``start_grasped``: the env's own scripted grasp.

This module sits above both the envs (:mod:`dextgen_ctrl.envs`) and the scripted policies
(:mod:`dextgen_ctrl.scripted_env`, :mod:`dextgen_ctrl.eigen_grasp`), so that an env imports no
policy: ``import dextgen_ctrl`` installs :func:`scripted_start_policy` as the envs' default
(:func:`dextgen_ctrl.envs.set_default_start_policy`); ``gymnasium.make(id, start_grasped=p)``
and ``GraspEnv(..., start_grasped=p)`` then use it unless ``start_policy=`` says otherwise.
"""

from __future__ import annotations

from typing import Any

__all__ = ["scripted_start_policy"]


def scripted_start_policy(env: Any) -> Any:
    """The :class:`~dextgen_ctrl.scripted_env.EnvPickPolicy` of ``env``; a hand that acts through
    eigengrasps gets its grasp of :data:`~dextgen_ctrl.eigen_grasp.EIGEN_GRASPS`, refused
    (``ValueError``, naming what there is) where there is none for its eigengrasps."""
    # imported here: ``import dextgen_ctrl`` imports this module and stays free of mujoco and mink
    from .eigen_grasp import eigen_grasp_for
    from .scripted_env import EnvPickPolicy

    u = env.unwrapped
    grasp = None if u.n_eigengrasps is None else eigen_grasp_for(u._hand_map, u.hand, u.object_name)
    return EnvPickPolicy(env, eigen_grasp=grasp)
