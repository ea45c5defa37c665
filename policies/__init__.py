"""DDPG + hindsight experience replay for goal-conditioned Gymnasium envs (Dext-Gen).

The learning side of DextGen; it never imports ``dextgen_ctrl`` and trains any
Gymnasium goal env (see :mod:`policies.rollout` for the env contract and the optional
attributes ``action_layout``, ``orientation_repr``, ``observation_layout``,
``orientation_obs_indices``, ``goal_orientation_indices`` and ``angle_threshold``).

Modules (one concept each):

* :mod:`policies.rotations` — torch 6D <-> rotation matrix (Gram–Schmidt), geodesic angle
* :mod:`policies.networks` — 3-head actor (translation / orientation / hand), critic
* :mod:`policies.normalizer` — running mean / std, orientation entries raw
* :mod:`policies.her` — episode replay buffer, HER "future" relabelling
* :mod:`policies.ddpg` — the agent: update step, targets, Polyak, exploration
* :mod:`policies.ddpg_loss` — the DDPG losses and their derivatives, written once for every update path
* :mod:`policies.update_step` — the end of an update (gradient average, optimiser), shared by both
* :mod:`policies.host_actor` — the actor's forward and exploration in numpy (rollouts on the CPU)
* :mod:`policies.fast_update` — the same update hand-written in bf16 (``precision``)
* :mod:`policies.update_graph` — that bf16 step as one pure function, for ``torch.compile`` (``compile``)
* :mod:`policies.timing` — seconds per training phase (the metrics' ``t_*`` columns)
* :mod:`policies.distributed` — torch.distributed helpers (no-ops in one process)
* :mod:`policies.liveness` — workers end with their launcher or a stopped peer
* :mod:`policies.checkpoint` — atomic files with ``format_version``
* :mod:`policies.runlock` — one live training process per run folder
* :mod:`policies.jsonout` — ``--json`` output without NaN (``null`` instead)
* :mod:`policies.config` — the run's config in sections (:class:`TrainConfig`), YAML and ``--set``
* :mod:`policies.checks` — the range checks each config section runs on itself
* :mod:`policies.rollout` — the goal-env contract (:func:`make_env`, :func:`inspect_env`) and episodes
* :mod:`policies.policy_file` — ``policy.pt``: written by the trainer, read by evaluation
* :mod:`policies.reports` — ``metrics.csv`` rows, TensorBoard, progress bar, ``config.yaml``
* :mod:`policies.train` — the run: set-up, the epoch loop, checkpoints (one worker process: :mod:`policies.worker`)
* :mod:`policies.evaluate` — :func:`load_policy` and greedy evaluation
* :mod:`policies.cli` — the ``dextgen train|eval|plot|experiment`` commands and the train flags
* :mod:`policies.plot` (the benchmarks: package :mod:`benchmarks`)
* :mod:`policies.toy_env` — tiny goal envs (``policies.toy_env:PointGoal-v0``) for tests
"""

from __future__ import annotations

import importlib

__all__ = ["load_policy", "Policy", "DDPGAgent", "HERReplayBuffer", "Normalizer", "FORMAT_VERSION"]

_LAZY = {
    "load_policy": "policies.evaluate",
    "Policy": "policies.evaluate",
    "DDPGAgent": "policies.ddpg",
    "HERReplayBuffer": "policies.her",
    "Normalizer": "policies.normalizer",
    "FORMAT_VERSION": "policies.checkpoint",
}


def __getattr__(name: str):  # lazy, so that ``import policies`` stays cheap
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'policies' has no attribute {name!r}")
