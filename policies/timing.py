"""Where a worker's training time goes: seconds per phase, with ``time.perf_counter``.

The trainer charges every second of its loop to one phase of :data:`PHASES` ("other" is
what no phase claimed). Phases are timed either as blocks (``with timer("rollout"): ...``)
or as laps inside one call (:meth:`PhaseTimer.mark`, then :meth:`PhaseTimer.lap` after each
part: :meth:`policies.ddpg.DDPGAgent.update` splits itself this way). A lap costs two clock
reads, so on a CPU every update is split.

On CUDA a kernel's time shows up where the host next waits for it, so a split needs a
synchronisation per lap: with ``sync`` given, only every ``sample_every``-th sequence of
laps (update) is split, with synchronisations; the others are timed whole, without, and
their time is shared out over the update's phases in the proportions of the split ones
when the seconds are read (:meth:`PhaseTimer.take`).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Callable, Iterator

__all__ = ["PHASES", "UPDATE_PHASES", "PhaseTimer"]

#: Every phase of a training loop, in the order of the metrics.
PHASES = (
    "rollout",  # env steps, actor calls, storing episodes and their normaliser sums
    "her_sample",  # sampling and relabelling a batch, and moving it to the device
    "update_forward",  # target, critic and actor forward passes and losses
    "update_backward",  # gradients of both losses
    "optimizer",  # the Adam step
    "grad_average",  # the gradient all-reduce over workers
    "target_update",  # Polyak averaging of the target networks
    "normalizer_sync",  # folding the normaliser sums in, summed over workers
    "test",  # greedy test episodes and the epoch's statistics reduction
    "checkpoint",  # checkpoint, policy, worker files, metrics.csv and TensorBoard
    "other",
)
UPDATE_PHASES = ("update_forward", "update_backward", "grad_average", "optimizer")


class PhaseTimer:
    """Seconds per phase since the last :meth:`take` (see the module doc).

    ``sync`` (e.g. ``torch.cuda.synchronize``) is called before every clock read of a
    split update; ``None`` on a CPU.
    """

    def __init__(self, sync: Callable[[], None] | None = None, sample_every: int = 16):
        self.sync = sync
        self.sample_every = max(1, int(sample_every)) if sync is not None else 1
        self._n_marks = 0
        self._split = True
        self._reset(time.perf_counter())

    def _reset(self, now: float) -> None:
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self._whole_updates = 0.0  # updates timed as a whole (CUDA, not sampled)
        self._start = now
        self._t = now

    @contextmanager
    def __call__(self, phase: str) -> Iterator[None]:
        t = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[phase] += time.perf_counter() - t

    def mark(self) -> None:
        """Start a sequence of laps (one update's :data:`UPDATE_PHASES`)."""
        self._n_marks += 1
        self._split = self._n_marks % self.sample_every == 0
        if self._split and self.sync is not None:
            self.sync()
        self._t = time.perf_counter()

    def lap(self, phase: str) -> None:
        """Charge the time since the last mark or lap to ``phase`` (or, in an update that is
        not split, to the updates timed whole)."""
        if self._split and self.sync is not None:
            self.sync()
        t = time.perf_counter()
        if self._split:
            self.seconds[phase] += t - self._t
        else:
            self._whole_updates += t - self._t
        self._t = t

    def take(self) -> dict[str, float]:
        """Seconds per phase since the last take (``other`` = the rest of the wall time);
        starts the next interval."""
        now = time.perf_counter()
        sec = dict(self.seconds)
        split = sum(sec[p] for p in UPDATE_PHASES)
        for p in UPDATE_PHASES:  # share out the updates that were timed whole
            sec[p] += self._whole_updates * (sec[p] / split if split > 0 else 1.0 / len(UPDATE_PHASES))
        sec["other"] = max(0.0, (now - self._start) - sum(v for k, v in sec.items() if k != "other"))
        self._reset(now)
        return sec
