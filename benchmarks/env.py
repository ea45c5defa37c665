"""How fast an env steps, and how much of that is the physics.

Each env step is timed against a replay of its own physics, so that the ratio shows what the
IK, the observation and Python add on top (``dextgen bench env``; :func:`bench_env` describes
the method and each field).
"""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import gc
import platform
import time
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import mujoco
import numpy as np

from dextgen_ctrl.envs import grasp_env
from dextgen_ctrl.scene import N_SUBSTEPS

__all__ = ["STALL_FACTOR", "bench_env"]

STALL_FACTOR = 10.0  #: a step or replay this many times its median is a VM stall (left out of the means)


def bench_env(env_id: str, steps: int = 5000, seed: int = 0, env_kwargs: dict | None = None) -> dict[str, Any]:
    """Benchmark ``env_id``: ``steps`` env steps with uniformly random actions (resetting at the
    end of each episode), every ``step`` call timed; after each one, exactly that step's 20
    ``mj_step`` calls are replayed, timed, on the env's own ``MjData`` from the state before the
    step and with the ``ctrl`` the step held (the pure physics cost of the same motion, under the
    same machine load). MuJoCo is deterministic, so the replay ends in the very state the env
    step left (checked: ``replay_mismatches`` counts the steps where it did not), and the env
    goes on from there. ``overhead_ratio = env_step_us / physics_us``: what the IK, the
    observation and Python add on top of the physics (target <= 1.25).

    Replaying on the env's own data matters: a replay on a second ``MjData`` puts that data
    through the caches between any two env steps, which no user's loop does, and slows each step.

    The means leave out the steps this VM stalled in (``stalled_steps``: an env step or its replay
    slower than :data:`STALL_FACTOR` times its median; both are dropped): a single pause of a VM
    is many steps long, so a few of them move a mean and the ratio of raw means
    (``overhead_ratio_raw``, also reported) swings between runs of the same code. The objects
    made during set-up are moved out of the garbage collector's reach (:func:`gc.freeze`, as the
    trainer does), so that a collector pause, which scales with the whole process's heap rather
    than with the env, does not land inside a timed step.

    Returns a JSON-serialisable dict with
    ``steps_per_s`` (steps per second of env time: step and reset calls, stalls included),
    ``env_step_us`` (mean ``step`` call; the means leave out the ``stalled_steps``, see
    :data:`STALL_FACTOR`; ``*_raw``: over all steps), ``reset_us``, ``physics_us`` (20
    ``mj_step`` on the same states),
    ``controller_us`` (the palm-pose controller's share of a step), ``other_us`` (the rest:
    action, observation, reward, wrappers, and the physics running slower inside the env step
    than in the replay), ``overhead_ratio``; ``env_physics_us`` (the env's own 20 ``mj_step``,
    timed in place) and ``overhead_ratio_in_env_physics`` = ``env_step_us / env_physics_us``
    (the share of IK, observation and Python alone, without that cache effect)."""
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    env = gym.make(env_id, disable_env_checker=True, **(env_kwargs or {}))
    u = env.unwrapped
    rec = _Record(np.empty(steps), np.empty(steps), np.zeros(steps), np.zeros(steps), [0])
    restore = _time_in_place(u, rec)
    rng = np.random.default_rng(seed)
    lo, hi = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    actions = rng.uniform(lo, hi, size=(steps, lo.shape[0])).astype(np.float32)
    replay = _Replay(u.model, u.data)
    gc.collect()
    gc.freeze()
    try:
        _run(env, actions, seed, replay, rec)
    finally:
        restore()
        gc.unfreeze()
    env.close()
    return _summary(env_id, seed, rec)


@dataclass
class _Record:
    """What a run measured: per step (s), and the resets and checks of the whole run."""

    step: np.ndarray  #: each env ``step`` call
    physics: np.ndarray  #: its replay: the same 20 ``mj_step`` alone
    controller: np.ndarray  #: the controller's ``step`` inside the env step (timed in place)
    env_physics: np.ndarray  #: the env's own 20 ``mj_step`` inside the env step (timed in place)
    cur: list[int]  #: the index of the step running, for the in-place timers
    reset: float = 0.0  #: all ``reset`` calls (s)
    n_resets: int = 0
    mismatches: int = 0  #: steps whose replay did not end in the env step's state
    errors: int = 0  #: steps that reported a physics error


def _time_in_place(u: Any, rec: _Record) -> Callable[[], None]:
    """Time the controller's ``step`` and the env's own 20 ``mj_step`` (the env module's
    ``mujoco``, proxied) where the env runs them, adding to ``rec`` at step ``rec.cur[0]``:
    the same physics as the replay, but after the controller and Python. Returns the undo."""
    ctrl_t, env_phys_t, cur = rec.controller, rec.env_physics, rec.cur
    controller = u.controller
    inner = controller.step

    def timed_step():  # the controller's share, measured in place
        t0 = time.perf_counter()
        out = inner()
        ctrl_t[cur[0]] += time.perf_counter() - t0
        return out

    controller.step = timed_step
    real_mujoco = grasp_env.mujoco

    class _TimedMujoco:
        def __getattr__(self, name):
            return getattr(real_mujoco, name)

        @staticmethod
        def mj_step(model, data, nstep=1):
            t0 = time.perf_counter()
            real_mujoco.mj_step(model, data, nstep=nstep)
            env_phys_t[cur[0]] += time.perf_counter() - t0

    grasp_env.mujoco = _TimedMujoco()

    def restore() -> None:
        controller.step = inner
        grasp_env.mujoco = real_mujoco

    return restore


class _Replay:
    """An env step's physics again, on the env's own data: from the state saved before the
    step, with the ``ctrl`` the step held, ``N_SUBSTEPS`` timed ``mj_step``; MuJoCo is
    deterministic, so it ends in the state the env step left (checked)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self.spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self.state = np.empty(mujoco.mj_stateSize(model, self.spec))
        self.after = np.empty(model.nq + model.nv)  # qpos, qvel the env step left

    def save(self) -> None:
        """Keep the state before the env step."""
        mujoco.mj_getState(self.model, self.data, self.state, self.spec)

    def replay(self) -> tuple[float, bool]:
        """(seconds of the replayed ``mj_step``, whether it ended where the env step did)."""
        m, d, after = self.model, self.data, self.after
        after[:m.nq], after[m.nq:] = d.qpos, d.qvel
        ctrl = d.ctrl.copy()  # the command held during that step
        mujoco.mj_setState(m, d, self.state, self.spec)
        d.ctrl[:] = ctrl
        t1 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=N_SUBSTEPS)
        seconds = time.perf_counter() - t1
        return seconds, np.array_equal(after[:m.nq], d.qpos) and np.array_equal(after[m.nq:], d.qvel)


def _run(env: gym.Env, actions: np.ndarray, seed: int, replay: _Replay, rec: _Record) -> None:
    """Step ``env`` through ``actions`` (reset first with ``seed``, and at each episode's end),
    timing every step and its replay into ``rec``."""
    step_t, phys_t, cur = rec.step, rec.physics, rec.cur
    t0 = time.perf_counter()
    env.reset(seed=seed)
    rec.reset += time.perf_counter() - t0
    rec.n_resets += 1
    for i in range(len(actions)):
        cur[0] = i
        replay.save()
        t0 = time.perf_counter()
        _, _, terminated, truncated, info = env.step(actions[i])
        step_t[i] = time.perf_counter() - t0
        phys_t[i], same = replay.replay()
        if not same:
            rec.mismatches += 1
        if "physics_error" in info:
            rec.errors += 1
        if terminated or truncated:
            t0 = time.perf_counter()
            env.reset()
            rec.reset += time.perf_counter() - t0
            rec.n_resets += 1


def _summary(env_id: str, seed: int, rec: _Record) -> dict[str, Any]:
    """The dict :func:`bench_env` returns, from what the run measured."""
    step_t, phys_t, steps = rec.step, rec.physics, len(rec.step)
    wall = float(np.sum(step_t)) + rec.reset
    # VM stalls: steps during which the process did not run are left out of the means,
    # pairwise (env step and replay of the same state): a step or replay slower than
    # STALL_FACTOR times its median. No env code path comes near that.
    kept = (step_t <= STALL_FACTOR * np.median(step_t)) & (phys_t <= STALL_FACTOR * np.median(phys_t))
    env_step_us = float(np.mean(step_t[kept]) * 1e6)
    physics_us = float(np.mean(phys_t[kept]) * 1e6)
    controller_us = float(np.mean(rec.controller[kept]) * 1e6)
    env_physics_us = float(np.mean(rec.env_physics[kept]) * 1e6)
    return {
        "env_id": env_id,
        "steps": steps,
        "seed": seed,
        "steps_per_s": steps / wall,
        "env_step_us": env_step_us,
        "env_step_median_us": float(np.median(step_t) * 1e6),
        "reset_us": rec.reset / rec.n_resets * 1e6,
        "physics_us": physics_us,
        "physics_median_us": float(np.median(phys_t) * 1e6),
        "controller_us": controller_us,
        "other_us": env_step_us - physics_us - controller_us,
        "env_physics_us": env_physics_us,
        "overhead_ratio": env_step_us / physics_us,
        "overhead_ratio_in_env_physics": env_step_us / env_physics_us,
        "overhead_ratio_median": float(np.median(step_t) / np.median(phys_t)),
        "stalled_steps": int(steps - np.count_nonzero(kept)),
        "env_step_us_raw": float(np.mean(step_t) * 1e6),
        "physics_us_raw": float(np.mean(phys_t) * 1e6),
        "overhead_ratio_raw": float(np.mean(step_t) / np.mean(phys_t)),
        "replay_mismatches": rec.mismatches,
        "physics_errors": rec.errors,
        "mujoco": mujoco.__version__,
        "machine": platform.machine(),
    }
