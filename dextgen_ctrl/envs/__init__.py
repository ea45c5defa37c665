"""Gymnasium environments of DextGen (see :mod:`.grasp_env` and :mod:`.layout`).

Registered ids (``max_episode_steps=50``)::

    DextGen/<Hand><Object>[Orient]-v2   Hand: ParallelJaw, Barrett, Shadow
    DextGen/<Hand>Reach[Orient]-v2      Object: Cube, Sphere, Cylinder, Mesh

Keyword arguments of ``gymnasium.make``: ``orientation_repr`` (``"6d"`` / ``"euler"``),
``orientation_control``, ``eigengrasps``, ``n_eigengrasps``, ``render_mode``, ``width``,
``height``, ``camera``. Registration is cheap (no model is built) and idempotent; importing
:mod:`dextgen_ctrl` does it. Without that import, ``gymnasium.make("dextgen_ctrl:DextGen/ParallelJawCube-v2")``
imports it first (Gymnasium >= 1.0 does not load the ``gymnasium.envs`` entry point that
``pyproject.toml`` declares; it is there for versions before 1.0).

``start_grasped`` (an exploration aid, see :class:`~.grasp_env.GraspEnv`) runs a start policy
that the env takes as its ``start_policy`` argument; the default is the one installed here with
:func:`set_default_start_policy` (``import dextgen_ctrl`` installs the env's scripted grasp), so
that the env package imports no policy.
"""

from __future__ import annotations

from typing import Any, Callable

from .layout import HAND_NAMES, OBJECT_NAMES, env_id

__all__ = ["ENV_IDS", "ENV_KWARGS", "check_env_request", "default_start_policy", "register_envs",
           "set_default_start_policy"]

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


#: The keyword arguments ``gymnasium.make`` accepts for a DextGen id (those of
#: :class:`~.grasp_env.GraspEnv` that the id does not fix), with Gymnasium's own.
ENV_KWARGS = ("orientation_repr", "orientation_control", "eigengrasps", "n_eigengrasps", "object_yaw_range",
              "render_mode", "width", "height", "camera")
_GYM_KWARGS = ("max_episode_steps", "disable_env_checker", "autoreset", "apply_api_compatibility")


def check_env_request(env_id: str, kwargs: dict | None = None) -> None:
    """Refuse, with a ``ValueError`` that says what is expected, an ``env_id`` that is not a
    DextGen id (listing them) or ``kwargs`` that are not keyword arguments of the envs (listing
    those); a Reach id with ``eigengrasps`` or ``n_eigengrasps`` (a Reach task has no hand
    command). What the values mean is checked by the env itself."""
    import difflib

    if env_id not in _IDS:
        near = difflib.get_close_matches(str(env_id), ENV_IDS, n=3, cutoff=0.6)
        hint = f" Did you mean {', '.join(near)}?" if near else ""
        raise ValueError(f"unknown env id {env_id!r}.{hint} The DextGen ids are: {', '.join(ENV_IDS)}")
    bad = sorted(k for k in (kwargs or {}) if k not in ENV_KWARGS + _GYM_KWARGS)
    if bad:
        raise ValueError(f"{env_id}: unknown keyword argument(s) {bad}; expected some of {list(ENV_KWARGS)}")
    if _IDS[env_id]["object"] is None:
        given = [k for k in ("eigengrasps", "n_eigengrasps") if (kwargs or {}).get(k) is not None]
        if given:
            raise ValueError(f"{env_id}: a Reach task has no hand command: {' and '.join(given)} do not apply")


def register_envs() -> None:
    """Register every ``DextGen/...`` id with Gymnasium (no-op for ids already registered)."""
    import gymnasium as gym

    for name, kwargs in _IDS.items():
        if name in gym.registry:
            continue
        gym.register(name, entry_point="dextgen_ctrl.envs.grasp_env:GraspEnv", kwargs=dict(kwargs),
                     max_episode_steps=MAX_EPISODE_STEPS)


_start_policy: Callable[[Any], Any] | None = None


def set_default_start_policy(factory: Callable[[Any], Any] | None) -> None:
    """Install ``factory`` (``factory(env)`` -> a :class:`~.grasp_env.StartPolicy`) as the start
    policy of every env built afterwards without ``start_policy=`` (``None`` removes it). The
    package above the envs and the scripted policies installs its scripted grasp at import."""
    global _start_policy
    if factory is not None and not callable(factory):
        raise ValueError(f"set_default_start_policy: expected a callable env -> policy or None, got {factory!r}")
    _start_policy = factory


def default_start_policy() -> Callable[[Any], Any] | None:
    """The start policy installed with :func:`set_default_start_policy` (``None`` if none)."""
    return _start_policy
