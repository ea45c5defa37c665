"""The search that found the eigengrasp grasps of :mod:`dextgen_ctrl.eigen_grasp`.

:func:`search_closed_weights` is a cross-entropy search over an :class:`~dextgen_ctrl.eigen_grasp.EigenGrasp`'s
closed weights and the palm's offsets from the object, each candidate scored by
:func:`lift_episodes`: episodes of :class:`~dextgen_ctrl.scripted_env.EnvPickPolicy` through the
env's own ``step``, on goals in the air (:func:`high_goal_seeds`), where the hold counts most.
It runs the scripted policy, so it lives apart from the grasp data, which the policy reads.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .eigen_grasp import EigenGrasp
from .pick_machine import LIFTED_HEIGHT
from .scripted_env import EnvPickPolicy

__all__ = ["HELD_HEIGHT", "HELD_STEPS", "HIGH_GOAL", "high_goal_seeds", "lift_episodes", "search_closed_weights"]


# --------------------------------------------------------------------------- the search


#: a held object is still this far above its start (m) ...
HELD_HEIGHT = LIFTED_HEIGHT
#: ... this many env steps after the carry began (or at the episode's last step, if sooner)
HELD_STEPS = 15
#: a goal more than this above the object's start (m) is a high one: only a held lift reaches it
HIGH_GOAL = 0.05


def lift_episodes(env: Any, grasp: EigenGrasp, seeds: Any) -> list[dict]:
    """Episodes of :class:`~dextgen_ctrl.scripted_env.EnvPickPolicy` with ``grasp`` through
    ``env.step`` (an env made with ``grasp``'s eigengrasps), one per seed: the object's highest
    rise above its start (m), whether it rose :data:`~dextgen_ctrl.pick_machine.LIFTED_HEIGHT`,
    whether it was still :data:`HELD_HEIGHT` up :data:`HELD_STEPS` steps after the carry began
    (``held``; a grasp that only scoops the object drops it by then), whether the last step
    succeeded, and whether the goal was a high one (:data:`HIGH_GOAL` above the object's start)."""
    u = env.unwrapped
    ol = u.observation_layout
    act = EnvPickPolicy(env, eigen_grasp=grasp)
    out = []
    for s in seeds:
        obs, info = env.reset(seed=int(s))
        act.reset()
        z0 = float(obs["observation"][ol["object_pos"]][2])
        rise, z, carry_at, z_held = 0.0, z0, None, None
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(act(obs))
            z = float(obs["observation"][ol["object_pos"]][2])
            rise = max(rise, z - z0)
            if carry_at is None and act.phase in ("carry", "hold"):
                carry_at = 0
            elif carry_at is not None:
                carry_at += 1
                if carry_at == HELD_STEPS:
                    z_held = z
            done = terminated or truncated
        if carry_at is not None and z_held is None:
            z_held = z  # the episode ended sooner
        out.append({"seed": int(s), "rise": rise, "lifted": rise > LIFTED_HEIGHT,
                    "held": z_held is not None and z_held - z0 > HELD_HEIGHT,
                    "success": bool(info.get("is_success", 0.0)),
                    "high_goal": bool(obs["desired_goal"][2] > z0 + HIGH_GOAL)})
    return out


def high_goal_seeds(env: Any, n: int, rng: np.random.Generator) -> list[int]:
    """``n`` reset seeds (from ``[10**6, 2 * 10**6)``, apart from the small seeds of the
    measures) whose goal lies :data:`HIGH_GOAL` above the object's start: episodes that only a
    grasp that holds the object in the air succeeds on."""
    ol = env.unwrapped.observation_layout
    out: list[int] = []
    while len(out) < n:
        s = int(rng.integers(10**6, 2 * 10**6))
        obs, _ = env.reset(seed=s)
        if obs["desired_goal"][2] > obs["observation"][ol["object_pos"]][2] + HIGH_GOAL:
            out.append(s)
    return out


def _score(episodes: list[dict]) -> float:
    """Half a point for the rise (up to 5 cm), one for a 3 cm lift, two for a hold, one for
    success, averaged: a grasp that lifts and drops scores less than one that keeps it up."""
    return float(np.mean([0.5 * min(max(e["rise"], 0.0) / 0.05, 1.0) + e["lifted"] + 2 * e["held"] + e["success"]
                          for e in episodes]))


def search_closed_weights(env: Any, start: EigenGrasp, *, iterations: int = 6, population: int = 8,
                          elite: int = 3, episodes: int = 4, seed: int = 0, sigma: float = 0.35,
                          offsets: bool = True, high_goals: bool = True, log: Any = None) -> EigenGrasp:
    """A cross-entropy search for the closed weights of ``start`` (and, with ``offsets``, the
    palm's offsets from the object: ``palm_offset``, ``palm_normal_offset``, within 4 cm of
    ``start``'s, and ``grasp_height`` within 2 cm), each candidate scored by :func:`_score` of
    :func:`lift_episodes` (the hold counts most) on ``episodes`` seeds drawn anew each iteration
    (with ``high_goals``, by :func:`high_goal_seeds`: goals in the air, where the carry must
    hold the object; the same seeds for every candidate of an iteration; the first candidate is
    the current mean). Returns ``start`` with the final mean (rounded to 3 decimals).

    ``log(record)``, where given, gets a dict per candidate (``iteration``, ``x``: weights then
    offsets, ``score``, ``lifted``, ``held``, ``success``) and one per iteration (``iteration``,
    ``mean``), so that an interrupted search still tells which candidates did well."""
    if iterations < 1 or population < 2 or not 1 <= elite <= population or episodes < 1:
        raise ValueError(f"search_closed_weights: expected iterations >= 1, population >= 2, "
                         f"1 <= elite <= population, episodes >= 1; got {iterations}, {population}, {elite}, {episodes}")
    rng = np.random.default_rng(seed)
    k = len(start.closed)
    sp = start.spec
    mu = np.array([*start.closed, *sp.palm_offset, sp.palm_normal_offset, sp.grasp_height], dtype=float)
    if not offsets:
        mu = mu[:k]
    m = mu.size
    sig = np.array([sigma] * k + [0.01] * (m - k))
    floor = np.array([0.05] * k + [0.002] * (m - k))
    reach = np.array([0.04, 0.04, 0.04, 0.02])[: m - k]
    lo = np.concatenate([np.full(k, -1.0), mu[k:] - reach])
    hi = np.concatenate([np.full(k, 1.0), mu[k:] + reach])

    def grasp(x: np.ndarray) -> EigenGrasp:
        spec = sp if m == k else dataclasses.replace(sp, palm_offset=(float(x[k]), float(x[k + 1])),
                                                     palm_normal_offset=float(x[k + 2]), grasp_height=float(x[k + 3]))
        return dataclasses.replace(start, spec=spec, closed=tuple(float(v) for v in x[:k]))

    for it in range(iterations):
        seeds = (high_goal_seeds(env, episodes, rng) if high_goals
                 else [int(v) for v in rng.integers(10**6, 2 * 10**6, episodes)])
        xs = [mu] + [np.clip(mu + sig * rng.standard_normal(m), lo, hi) for _ in range(population - 1)]
        scores = []
        for x in xs:
            eps = lift_episodes(env, grasp(x), seeds)
            scores.append(_score(eps))
            if log is not None:
                log({"iteration": it, "x": [round(float(v), 4) for v in x], "score": scores[-1],
                     **{key: float(np.mean([e[key] for e in eps])) for key in ("lifted", "held", "success")}})
        best = np.array([xs[i] for i in np.argsort(scores)[::-1][:elite]])
        mu = best.mean(axis=0)
        sig = np.maximum(0.7 * sig + 0.3 * best.std(axis=0), floor)
        if log is not None:
            log({"iteration": it, "mean": [round(float(v), 4) for v in mu]})
    return grasp(np.round(mu, 3))
