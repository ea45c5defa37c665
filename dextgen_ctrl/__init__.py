"""DextGen control side: scenes, rotations, palm-pose controller, hand maps, scripted grasps, envs.

Importing the package registers the ``DextGen/...`` Gymnasium environments. The names in
:data:`__all__` are the public API; each is imported from its module on first use (PEP 562),
so ``import dextgen_ctrl`` loads neither MuJoCo nor the controller:

    from dextgen_ctrl import PalmPoseController, load_scene
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any

# Offscreen rendering without a display: EGL (Mesa) unless the user chose a backend.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

#: the public names, by the module (of this package) that defines them
_API: dict[str, tuple[str, ...]] = {
    "scene": ("ARM_HOME", "ARM_JOINTS", "CONTROL_PERIOD", "HANDS", "N_SUBSTEPS", "OBJECTS", "TABLE_TOP_Z",
              "HandInfo", "ObjectInfo", "hand_info", "hand_xml", "load_scene", "object_info"),
    "controller": ("PalmPoseController",),
    "controller_params": ("MIN_PALM_HEIGHT", "PANDA_VELOCITY_LIMITS", "ControllerParams"),
    "controller_protocol": ("PalmController",),
    "pink_controller": ("BACKENDS", "ArmInterface", "PinkPalmPoseController", "make_controller"),
    "hand_maps": ("EigengraspFileError", "Eigengrasps", "HandCommandMap", "default_eigengrasp_file",
                  "hand_actuator_names", "load_eigengrasps"),
    "rotations": ("euler_to_matrix", "geodesic_angle", "gram_schmidt", "matrix_from_rot6d", "matrix_to_euler",
                  "matrix_to_quat", "quat_to_matrix", "random_rotation", "rot6d_from_matrix", "rotation_about"),
    "pick_machine": ("GraspSpec",),
    "scripted": ("GOAL_TOLERANCE", "GRASPS", "PickAndPlace", "evaluate_scripted", "grasp_spec", "place_object",
                 "sample_episode"),
    "scripted_env": ("EnvPickPolicy", "evaluate_env_scripted", "make_env_policy", "reach_policy"),
    "eigen_grasp": ("EigenGrasp", "eigen_grasp_for"),
    "episode": ("Episode", "load_episode", "record_episode", "save_episode"),
    "viewer": ("EpisodeViewer",),
    "envs": ("ENV_IDS", "register_envs"),
    "video": ("RenderingUnavailable", "make_renderer", "write_image", "write_video"),
    "render": ("render_episodes",),
}
_MODULE_OF: dict[str, str] = {name: module for module, names in _API.items() for name in names}

__all__ = sorted(_MODULE_OF)

if TYPE_CHECKING:  # the same names for type checkers and editors (tests/test_public_api.py checks)
    from .controller import PalmPoseController
    from .controller_params import MIN_PALM_HEIGHT, PANDA_VELOCITY_LIMITS, ControllerParams
    from .controller_protocol import PalmController
    from .eigen_grasp import EigenGrasp, eigen_grasp_for
    from .envs import ENV_IDS, register_envs
    from .episode import Episode, load_episode, record_episode, save_episode
    from .hand_maps import (EigengraspFileError, Eigengrasps, HandCommandMap, default_eigengrasp_file,
                            hand_actuator_names, load_eigengrasps)
    from .pick_machine import GraspSpec
    from .pink_controller import BACKENDS, ArmInterface, PinkPalmPoseController, make_controller
    from .render import render_episodes
    from .rotations import (euler_to_matrix, geodesic_angle, gram_schmidt, matrix_from_rot6d, matrix_to_euler,
                            matrix_to_quat, quat_to_matrix, random_rotation, rot6d_from_matrix, rotation_about)
    from .scene import (ARM_HOME, ARM_JOINTS, CONTROL_PERIOD, HANDS, N_SUBSTEPS, OBJECTS, TABLE_TOP_Z, HandInfo,
                        ObjectInfo, hand_info, hand_xml, load_scene, object_info)
    from .scripted import (GOAL_TOLERANCE, GRASPS, PickAndPlace, evaluate_scripted, grasp_spec, place_object,
                           sample_episode)
    from .scripted_env import EnvPickPolicy, evaluate_env_scripted, make_env_policy, reach_policy
    from .video import RenderingUnavailable, make_renderer, write_image, write_video
    from .viewer import EpisodeViewer


def __getattr__(name: str) -> Any:
    """A public name, imported from its module the first time it is asked for, then kept here."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


# Without the envs (an ImportError in them) the package still imports, with no env registered:
# the scenes and the controllers need no env.
try:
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
