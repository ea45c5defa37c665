"""Raw physics rate of a scene: the floor under every env and controller figure."""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import time
from typing import Any

import mujoco
import numpy as np

from dextgen_ctrl import scene

__all__ = ["bench_physics"]


def bench_physics(hand: str, obj: str | None, steps: int = 20000, seed: int = 0) -> dict[str, Any]:
    """Raw ``mj_step`` rate of a scene from its home keyframe, hand commands held."""
    model = scene.load_scene(hand, obj)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(seed)
    for _ in range(200):  # settle
        mujoco.mj_step(model, data)
    best = 0.0
    for _ in range(3):
        data.qvel += rng.normal(scale=1e-3, size=model.nv)
        t0 = time.perf_counter()
        for _ in range(steps // 3):
            mujoco.mj_step(model, data)
        best = max(best, (steps // 3) / (time.perf_counter() - t0))
    return {"hand": hand, "object": obj, "steps_per_s": round(best, 1), "steps": steps,
            "warnings": int(data.warning.number.sum()), "nq": int(model.nq), "ncon_final": int(data.ncon)}
