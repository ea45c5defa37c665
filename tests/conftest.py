"""Test-wide settings: offscreen rendering through EGL unless the user chose a backend.

MuJoCo picks its GL backend when it is first imported, so this runs before any test module.
"""

import os

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"
