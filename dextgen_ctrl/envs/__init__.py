"""Gymnasium environments of DextGen (see :mod:`.grasp_env` and :mod:`.layout`).

Registered ids (``max_episode_steps=50``)::

    DextGen/<Hand><Object>[Orient]-v1   Hand: ParallelJaw, Barrett, Shadow
    DextGen/<Hand>Reach[Orient]-v1      Object: Cube, Sphere, Cylinder, Mesh

Keyword arguments of ``gymnasium.make``: ``orientation_repr`` (``"6d"`` / ``"euler"``),
``orientation_control``, ``eigengrasps``, ``n_eigengrasps``, ``render_mode``, ``width``,
``height``, ``camera``. Registration is cheap (no model is built) and idempotent; importing
:mod:`dextgen_ctrl` does it. Without that import, ``gymnasium.make("dextgen_ctrl:DextGen/ParallelJawCube-v1")``
imports it first (Gymnasium >= 1.0 no longer loads the ``gymnasium.envs`` entry point that
``pyproject.toml`` declares; it is kept for older versions).
"""

from __future__ import annotations

from .layout import HAND_NAMES, OBJECT_NAMES, env_id

__all__ = ["ENV_IDS", "register_envs"]

MAX_EPISODE_STEPS = 50


def _all_ids() -> dict[str, dict]:
    out = {}
    for hand in HAND_NAMES.values():
        for obj in (*OBJECT_NAMES.values(), None):
            for orient in (False, True):
                out[env_id(hand, obj, orient)] = {"hand": hand, "object": obj, "orient": orient}
    return out


_IDS = _all_ids()
ENV_IDS: tuple[str, ...] = tuple(_IDS)  #: every registered id


def register_envs() -> None:
    """Register every ``DextGen/...`` id with Gymnasium (no-op for ids already registered)."""
    import gymnasium as gym

    for name, kwargs in _IDS.items():
        if name in gym.registry:
            continue
        gym.register(name, entry_point="dextgen_ctrl.envs.grasp_env:GraspEnv", kwargs=dict(kwargs),
                     max_episode_steps=MAX_EPISODE_STEPS)
