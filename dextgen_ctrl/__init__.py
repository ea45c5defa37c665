"""DextGen control side: scenes, rotations, palm-pose controller, hand maps, envs.

Importing the package registers the ``DextGen/...`` Gymnasium environments.
"""

from __future__ import annotations

import os

# Offscreen rendering without a display: EGL (Mesa) unless the user chose a backend.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

try:  # the envs module is optional while the package is being assembled
    from .envs import register_envs as _register_envs
except ImportError:  # pragma: no cover
    _register_envs = None
if _register_envs is not None:
    from .envs import set_default_start_policy as _set_default_start_policy
    from .grasped_start import scripted_start_policy as _scripted_start_policy

    # the envs take the grasp of ``start_grasped`` as an argument; this package, above both the
    # envs and the scripted policies, supplies the default
    _set_default_start_policy(_scripted_start_policy)
    _register_envs()
