"""Test-wide settings: offscreen rendering through EGL unless the user chose a backend.

MuJoCo picks its GL backend when it is first imported, so this runs before any test module.
"""

import os

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"


import pytest  # noqa: E402

#: the reasons a test may skip: what a machine can lack. Under CI (CI=true) any other skip fails,
#: so that a break cannot pass for a missing feature.
MACHINE_SKIPS = ("no libEGL", "no C++ compiler", "needs /proc", "reads /proc",
                 "shared-memory reduction needs x86-64", "no CUDA")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if os.environ.get("CI") != "true" or not rep.skipped or hasattr(rep, "wasxfail"):
        return
    reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
    reason = reason.removeprefix("Skipped: ")
    if not reason.startswith(MACHINE_SKIPS):
        rep.outcome = "failed"
        rep.longrepr = f"unexpected skip under CI (allowed: what the machine lacks, {MACHINE_SKIPS}): {reason}"
