"""How fast an env steps, and how much of that is the physics.

``bench_env(env_id)`` runs ``steps`` env steps with uniformly random actions (resetting at the
end of each episode), timing every ``step`` call, and replays each step's 20 ``mj_step`` calls
on a second ``MjData`` from the same state and the same held ``ctrl`` (the pure physics cost of
the same motion). ``overhead_ratio = env_step_us / physics_us``: what the IK, the observation
and Python add on top of the physics (target <= 1.25).

The env and the replay alternate in blocks of ``block`` steps (an env block, then the replay
of that block): both see the same machine load over the run, and neither runs between two
steps of the other. (Replaying after every single env step, as this benchmark did first, put a
second simulation's data through the caches between any two env steps, a situation no user
has: it made each env step ~40 us slower than the same env stepping alone.)
The objects made during set-up are moved out of the garbage collector's reach
(:func:`gc.freeze`, as the trainer does), so that a collector pause, which scales with the
whole process's heap rather than with the env, does not land inside a timed step.
``dextgen bench env --env ID --steps 5000 --json`` prints the dict.
"""

from __future__ import annotations

import gc
import platform
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

__all__ = ["bench_env"]


def bench_env(env_id: str, steps: int = 5000, seed: int = 0, env_kwargs: dict | None = None,
              block: int = 100) -> dict[str, Any]:
    """Benchmark ``env_id`` (see the module doc). Returns a JSON-serialisable dict with
    ``steps_per_s`` (steps per second of env time: step and reset calls), ``env_step_us`` (mean
    ``step`` call), ``reset_us``, ``physics_us`` (20 ``mj_step`` on the same states),
    ``controller_us`` (the palm-pose controller's share of a step), ``other_us`` (the rest:
    action, observation, reward, wrappers, and the physics running slower inside the env step
    than in the replay), ``overhead_ratio``; ``env_physics_us`` (the env's own 20 ``mj_step``,
    timed in place) and ``overhead_ratio_in_env_physics`` = ``env_step_us / env_physics_us``
    (the share of IK, observation and Python alone, without that cache effect)."""
    import dextgen_ctrl  # noqa: F401  (registers the ids)

    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    env = gym.make(env_id, disable_env_checker=True, **(env_kwargs or {}))
    u = env.unwrapped
    m, d = u.model, u.data
    n_sub = 20
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    size = mujoco.mj_stateSize(m, spec)
    step_t = np.empty(steps)

    ctrl_time = [0.0]
    controller = u.controller
    inner = controller.step

    def timed_step():  # the controller's share, measured in place
        t0 = time.perf_counter()
        out = inner()
        ctrl_time[0] += time.perf_counter() - t0
        return out

    controller.step = timed_step
    # The env's own 20 mj_step, timed in place (the env module's mujoco, proxied): the same
    # physics as the replay, but run where the env runs it, after the controller and Python.
    from . import grasp_env

    env_phys_time = [0.0]
    real_mujoco = grasp_env.mujoco

    class _TimedMujoco:
        def __getattr__(self, name):
            return getattr(real_mujoco, name)

        @staticmethod
        def mj_step(model, data, nstep=1):
            t0 = time.perf_counter()
            real_mujoco.mj_step(model, data, nstep=nstep)
            env_phys_time[0] += time.perf_counter() - t0

    grasp_env.mujoco = _TimedMujoco()
    rng = np.random.default_rng(seed)
    lo, hi = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    actions = rng.uniform(lo, hi, size=(steps, lo.shape[0])).astype(np.float32)
    phys = mujoco.MjData(m)  # the physics replay
    states = np.empty((block, size))
    ctrls = np.empty((block, m.nu))
    phys_t = np.empty(steps)
    reset_t, n_resets, errors, wall = 0.0, 0, 0, 0.0
    gc.collect()
    gc.freeze()
    try:
        t0 = time.perf_counter()
        env.reset(seed=seed)
        reset_t += time.perf_counter() - t0
        n_resets += 1
        for start in range(0, steps, block):
            stop = min(start + block, steps)
            for i in range(start, stop):  # env block
                mujoco.mj_getState(m, d, states[i - start], spec)
                t0 = time.perf_counter()
                _, _, terminated, truncated, info = env.step(actions[i])
                step_t[i] = time.perf_counter() - t0
                ctrls[i - start] = d.ctrl  # the command held during that step
                if "physics_error" in info:
                    errors += 1
                if terminated or truncated:
                    t0 = time.perf_counter()
                    env.reset()
                    reset_t += time.perf_counter() - t0
                    n_resets += 1
            for i in range(start, stop):  # its physics replay
                mujoco.mj_setState(m, phys, states[i - start], spec)
                phys.ctrl[:] = ctrls[i - start]
                t1 = time.perf_counter()
                mujoco.mj_step(m, phys, nstep=n_sub)
                phys_t[i] = time.perf_counter() - t1
    finally:
        controller.step = inner
        grasp_env.mujoco = real_mujoco
        gc.unfreeze()
    env.close()
    wall = float(np.sum(step_t)) + reset_t

    env_step_us = float(np.mean(step_t) * 1e6)
    physics_us = float(np.mean(phys_t) * 1e6)
    controller_us = ctrl_time[0] / steps * 1e6
    env_physics_us = env_phys_time[0] / steps * 1e6
    return {
        "env_id": env_id,
        "steps": steps,
        "seed": seed,
        "steps_per_s": steps / wall,
        "env_step_us": env_step_us,
        "env_step_median_us": float(np.median(step_t) * 1e6),
        "reset_us": reset_t / n_resets * 1e6,
        "physics_us": physics_us,
        "physics_median_us": float(np.median(phys_t) * 1e6),
        "controller_us": controller_us,
        "other_us": env_step_us - physics_us - controller_us,
        "env_physics_us": env_physics_us,
        "overhead_ratio": env_step_us / physics_us,
        "overhead_ratio_in_env_physics": env_step_us / env_physics_us,
        "overhead_ratio_median": float(np.median(step_t) / np.median(phys_t)),
        "block": block,
        "physics_errors": errors,
        "mujoco": mujoco.__version__,
        "machine": platform.machine(),
    }
