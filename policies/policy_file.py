"""``policy.pt``: what a trained policy is, written by the trainer and read by evaluation.

The file holds what acting needs and nothing to resume: the actor's weights, the observation
and goal normalisers, the action heads and bounds, the sizes, the env id and kwargs it trained
on, the curriculum's ``angle_threshold``, the epoch and its test success, and the env's
``action_digest`` (what the action means, e.g. its eigengrasp basis). It loads with
``torch.load(weights_only=True)`` and carries ``format_version`` and ``kind: policy``
(:func:`policies.checkpoint.load_file` checks both). A policy acts only on an env whose
action means what it meant in training: :func:`check_action_digest` refuses the others, on
evaluation and on ``--resume``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from .checkpoint import POLICY_NAME, load_file, resolve_run_file

if TYPE_CHECKING:
    from .config import TrainConfig
    from .ddpg import DDPGAgent
    from .rollout import EnvSpec

__all__ = ["KIND", "policy_payload", "read_policy", "check_action_digest", "check_resumed_action"]

#: the ``kind`` of a policy file
KIND = "policy"


def policy_payload(agent: DDPGAgent, spec: EnvSpec, cfg: TrainConfig, threshold: float | None,
                   epoch: int, success: float) -> dict[str, Any]:
    """The contents of ``policy.pt`` after ``epoch`` (loadable with ``weights_only=True``)."""
    return {
        "actor": {k: v.detach().cpu() for k, v in agent.actor.state_dict().items()},
        "o_norm": agent.o_norm.state_dict(),
        "g_norm": agent.g_norm.state_dict(),
        "heads": [h.to_list() for h in spec.heads],
        "hidden": list(cfg.agent.hidden),
        "obs_dim": spec.obs_dim,
        "goal_dim": spec.goal_dim,
        "act_dim": spec.act_dim,
        "action_low": torch.as_tensor(spec.action_low),
        "action_high": torch.as_tensor(spec.action_high),
        "observation_layout": spec.observation_layout,
        "orientation_repr": spec.orientation_repr,
        "env_id": cfg.env_id,
        "env_kwargs": json.dumps(cfg.env_kwargs),
        "angle_threshold": threshold,
        "episode_length": spec.T,
        "epoch": epoch,
        "success_rate": success,
        "action_digest": spec.action_digest,
    }


def read_policy(run: str | os.PathLike) -> tuple[Path, dict[str, Any]]:
    """The path and contents of ``RUN/policy.pt`` (or of the policy file ``run``), its
    ``format_version`` and ``kind`` checked."""
    path = resolve_run_file(run, POLICY_NAME)
    return path, load_file(path, KIND, "cpu", weights_only=True)


def check_action_digest(trained: str | None, now: str | None, where: str) -> None:
    """Raise a ``ValueError`` (naming ``where``) when the env's ``action_digest`` ``now``
    differs from the one the policy ``trained`` with; either unknown (``None``) passes."""
    if trained is not None and now is not None and trained != now:
        raise ValueError(f"{where}: the env's action means something else than when the policy trained "
                         f"(action_digest {now[:12]} against {trained[:12]}): its eigengrasp file changed, "
                         f"or its path resolves to another file now")


def check_resumed_action(run: Path, spec: EnvSpec) -> None:
    """Refuse to resume ``run`` when the env's action means something else than in the run's
    ``policy.pt`` (a run with no policy file yet passes)."""
    path = run / POLICY_NAME
    if spec.action_digest is None or not path.is_file():
        return
    trained = load_file(path, KIND, "cpu", weights_only=True).get("action_digest")
    check_action_digest(trained, spec.action_digest, f"--resume {run} ({path})")
