"""What the two DDPG updates share: the end of a step, and the types they pass around.

:meth:`policies.ddpg.DDPGAgent.update` (autograd) and :class:`policies.fast_update.BF16Update`
(hand-written bf16) both end the same way: the gradients are averaged over the workers (one
call of the agent's gradient reducer for both networks), then the optimiser steps, and each of
the two is one timed phase (:data:`policies.timing.UPDATE_PHASES`). Both modules import this
one, so that neither imports the other's internals; their losses come from
:mod:`policies.ddpg_loss`.
"""

from __future__ import annotations

from typing import Callable, Sequence

import torch

__all__ = ["Lap", "GradReduce", "no_lap", "reduce_and_step"]

#: Charges the time since the previous lap to the named phase (:meth:`policies.timing.PhaseTimer.lap`).
Lap = Callable[[str], None]
#: Averages the ``.grad`` of the given parameters over the workers, in place
#: (:class:`policies.distributed.GradReducer`, or :func:`policies.distributed.all_reduce_grads`).
GradReduce = Callable[[Sequence[torch.Tensor]], None]


def no_lap(name: str) -> None:
    """The lap of an untimed update: nothing."""
    return None


def reduce_and_step(params: Sequence[torch.Tensor], reduce: GradReduce, step: Callable[[], None], lap: Lap) -> None:
    """Close the backward phase, average the gradients of ``params`` over the workers (one call
    for both networks) and take the optimiser ``step``, each a phase of ``lap``."""
    lap("update_backward")
    reduce(params)
    lap("grad_average")
    step()
    lap("optimizer")
