"""The bf16 DDPG step as one pure function of tensors, compiled with ``torch.compile``.

:class:`policies.fast_update.BF16Update` computes the step by hand in eager mode: a few dozen
bf16 matrix products and about two hundred small operations, each paying its Python and
dispatch overhead. This module writes the same step (the same target, losses, products in
bf16 with the output layers, heads and losses in fp32) as a function without ``out=`` or
data-dependent branches, so that inductor can trace it whole, fuse the element-wise work
around the products into C++ loops and call it from a C++ wrapper. It returns the flat fp32
gradients of both networks in the optimiser's order and the step's statistics; the caller
averages them over the workers and takes the Adam step, as for the hand-written step. The
losses and the gradients its backward pass starts from are :mod:`policies.ddpg_loss`'s
functions, traced into the graph.

:func:`compile_step` compiles it once per agent and batch size (the first call traces and
builds it; inductor's on-disk cache shortens the builds after the first) and returns
``None`` where it cannot (no C++ compiler, or a compile error), so that the caller keeps the
hand-written step.
"""

from __future__ import annotations

import itertools
import shutil
import types
import warnings
from typing import Callable, NamedTuple, Sequence

import torch

from .ddpg_loss import (LossSettings, actor_loss, actor_loss_grad, critic_loss, critic_loss_grad, regulariser,
                        regulariser_grad, td_target)
from .rotations import _EPS, _gs_backward, _gs_forward

__all__ = ["StepSpec", "heads_forward", "heads_backward", "make_step", "compile_step", "can_compile"]

_BF16 = torch.bfloat16
_STEP_IDS = itertools.count()


class StepSpec(NamedTuple):
    """The constants of one agent's step (shapes, head slices, the losses' constants)."""

    obs_dim: int
    goal_dim: int
    rot6d: tuple[tuple[int, int], ...]  # the 6D parts of the action, (start, stop)
    orient: tuple[int, int] | None  # the orientation head (its pre-activations are regularised)
    loss: LossSettings  # (its BC settings unused: batches with demonstrations take the hand-written passes)


def _hidden(ws: Sequence[torch.Tensor], h: torch.Tensor) -> list[torch.Tensor]:
    """The ReLU layers (weights and biases alternating in ``ws``, bf16) on ``h``: their outputs."""
    hs = []
    for i in range(len(ws) // 2):
        h = torch.relu(torch.addmm(ws[2 * i + 1], h, ws[2 * i].t()))
        hs.append(h)
    return hs


def _hidden_backward(ws: Sequence[torch.Tensor], x: torch.Tensor, hs: list[torch.Tensor], d: torch.Tensor,
                     rows: int) -> tuple[list[torch.Tensor], torch.Tensor]:
    """Back through the ReLU layers from ``d`` (bf16, the last layer's pre-activation gradient,
    all rows): the fp32 weight and bias gradients from the first ``rows`` rows, and the first
    layer's pre-activation gradient (all rows)."""
    grads: list = [None] * len(ws)
    for i in range(len(hs) - 1, -1, -1):
        inp = hs[i - 1] if i > 0 else x
        grads[2 * i] = torch.mm(d[:rows].t(), inp[:rows]).float()
        grads[2 * i + 1] = d[:rows].float().sum(0)
        if i > 0:
            d = (torch.mm(d, ws[2 * i]) * (hs[i - 1] > 0)).to(_BF16)
    return grads, d


def heads_forward(pre: torch.Tensor, rot6d: Sequence[tuple[int, int]]) -> tuple[torch.Tensor, torch.Tensor, list]:
    """``(pi, tanh(pre), saved)``: the actor's heads in fp32, Gram–Schmidt on the 6D parts
    ``rot6d`` (``(start, stop)``); ``saved`` holds, per part, what :func:`heads_backward` needs.
    Both bf16 updates call it (branch-free under ``torch.compile``)."""
    t = torch.tanh(pre)
    if not rot6d:
        return t, t, []
    parts, saved, pos = [], [], 0
    for start, stop in rot6d:
        if start > pos:
            parts.append(t[:, pos:start])
        x = t[:, start:stop]
        s = _gs_forward(x, _EPS)
        saved.append((x,) + s)
        parts += [s[0], s[1]]
        pos = stop
    if pos < t.shape[1]:
        parts.append(t[:, pos:])
    return torch.cat(parts, -1), t, saved


def heads_backward(d_pi: torch.Tensor, rot6d: Sequence[tuple[int, int]], saved: list) -> torch.Tensor:
    """The gradient in ``tanh(pre)`` from that in ``pi``: back through Gram–Schmidt on the 6D
    parts (the other columns pass through)."""
    if not saved:
        return d_pi
    parts, pos = [], 0
    for (start, stop), s in zip(rot6d, saved):
        if start > pos:
            parts.append(d_pi[:, pos:start])
        parts.append(_gs_backward(d_pi[:, start:stop], *s))
        pos = stop
    if pos < d_pi.shape[1]:
        parts.append(d_pi[:, pos:])
    return torch.cat(parts, -1)


def make_step(spec: StepSpec) -> Callable[..., tuple[torch.Tensor, torch.Tensor]]:
    """The step for ``spec`` as a function of the batch, the normaliser's statistics and the
    weights (see :meth:`policies.fast_update.BF16Update` for the arguments); it returns
    ``(flat fp32 gradients, [critic_loss, actor_loss, mean Q, regulariser])``. Call it with
    grad mode off."""
    in_dim = spec.obs_dim + spec.goal_dim
    L = spec.loss
    gamma, tlo, thi, action_l2, preact_reg = L.gamma, L.target_low, L.target_high, L.action_l2, L.preact_reg
    orient = spec.orient

    def step(obs, obs_next, g, actions, rewards, mean, std, lo, hi,
             aw, a_out_w, a_out_b, atw, at_out_w, at_out_b, cw, c_out_w, c_out_b, ctw, ct_out_w, ct_out_b):
        B = obs.shape[0]
        x = torch.clamp((torch.cat((obs, g), -1) - mean) / std, lo, hi)
        x2 = torch.clamp((torch.cat((obs_next, g), -1) - mean) / std, lo, hi)
        x16 = x.to(_BF16)
        # the target actor on x2 and the actor on x share one pass through the heads
        pre_t = torch.addmm(at_out_b, _hidden(atw, x2.to(_BF16))[-1].float(), at_out_w.t())
        hs_a = _hidden(aw, x16)
        top_a = hs_a[-1].float()
        pre = torch.addmm(a_out_b, top_a, a_out_w.t())
        pi2, t2, saved2 = heads_forward(torch.cat((pre_t, pre)), spec.rot6d)
        pi_t, pi, t = pi2[:B], pi2[B:], t2[B:]
        saved = [tuple(s[B:] for s in sv) for sv in saved2]
        # the target y, then the critic on [x, a] (rows :B) and [x, pi] (rows B:) at once
        q2 = torch.addmm(ct_out_b, _hidden(ctw, torch.cat((x2, pi_t), -1).to(_BF16))[-1].float(), ct_out_w.t())
        y = td_target(rewards, q2.squeeze(-1), gamma, tlo, thi)
        xc = torch.cat((torch.cat((x, actions), -1), torch.cat((x, pi), -1))).to(_BF16)
        hs_c = _hidden(cw, xc)
        top_c = hs_c[-1].float()
        q = torch.addmm(c_out_b, top_c, c_out_w.t())
        q_a, q_pi = q[:B, 0], q[B:, 0]
        pre_o = pre[:, orient[0]:orient[1]] if orient is not None else None
        reg = regulariser(pi, pre_o, action_l2, preact_reg)
        c_loss, a_loss = critic_loss(q_a, y), actor_loss(q_pi, reg)
        # back through the critic: d/dq of the critic loss (rows :B) and of the actor loss (rows B:)
        dq = torch.cat((critic_loss_grad(q_a, y), actor_loss_grad(q_pi))).unsqueeze(-1)
        gc_out_w, gc_out_b = dq[:B].t() @ top_c[:B], dq[:B].sum(0)
        gc, d_first = _hidden_backward(cw, xc, hs_c, ((dq * c_out_w) * (top_c > 0)).to(_BF16), B)
        d_pi = torch.mm(d_first[B:], cw[0][:, in_dim:]).float()
        # back through the actor's heads in fp32 (the regulariser, Gram–Schmidt, tanh), then its trunk
        d_pi_reg, d_pre_reg = regulariser_grad(pi, pre_o, action_l2, preact_reg)
        if d_pi_reg is not None:
            d_pi = d_pi + d_pi_reg
        d_pre = heads_backward(d_pi, spec.rot6d, saved) * (1.0 - t * t)
        if d_pre_reg is not None:
            o0, o1 = orient
            d_pre = torch.cat((d_pre[:, :o0], d_pre[:, o0:o1] + d_pre_reg, d_pre[:, o1:]), -1)
        ga_out_w, ga_out_b = d_pre.t() @ top_a, d_pre.sum(0)
        ga, _ = _hidden_backward(aw, x16, hs_a, ((d_pre @ a_out_w) * (top_a > 0)).to(_BF16), B)
        flat = torch.cat([gr.reshape(-1) for gr in ga + [ga_out_w, ga_out_b] + gc + [gc_out_w, gc_out_b]])
        return flat, torch.stack((c_loss, a_loss, q_a.mean(), reg))

    # torch.compile keeps its graphs on the function's code object, at most
    # ``recompile_limit`` of them, shared by every step this function makes: each step gets a
    # code object of its own, so that one agent's graph never evicts another's (or, past the
    # limit, silently leaves a step uncompiled) in a process with several agents.
    code = step.__code__.replace(co_name=f"step_{next(_STEP_IDS)}")
    return types.FunctionType(code, step.__globals__, code.co_name, step.__defaults__, step.__closure__)


def can_compile() -> bool:
    """Whether inductor can build C++ here (a C++ compiler on ``PATH``)."""
    return any(shutil.which(c) for c in ("g++", "c++", "clang++"))


def compile_step(spec: StepSpec, example_args: Sequence) -> Callable | None:
    """:func:`make_step` compiled (inductor, C++ wrapper, one graph) and built on
    ``example_args`` (the shapes it will see), or ``None`` with a warning where it cannot be."""
    if not can_compile():
        warnings.warn("compile: no C++ compiler on PATH; using the hand-written bf16 update", stacklevel=3)
        return None
    import torch._inductor.config as inductor_config

    fn = torch.compile(make_step(spec), fullgraph=True, dynamic=False)
    try:
        # One compile process (no worker pool beside the trainer's processes); the C++ wrapper
        # calls the kernels without a Python line per kernel; the fused element-wise kernels
        # run on one thread (they are small; the matrix products keep torch's threads). Grad
        # mode off, as in the update: the graph is guarded on it, and a call in another mode
        # would compile a second one.
        options = {"compile_threads": 1, "cpp_wrapper": True, "cpp.threads": 1}
        with torch.no_grad(), inductor_config.patch(options):
            fn(*example_args)
    except Exception as e:  # noqa: BLE001 - any failure to build keeps the hand-written step
        warnings.warn(f"compile: torch.compile of the bf16 update failed ({type(e).__name__}: {e}); "
                      "using the hand-written bf16 update", stacklevel=3)
        return None
    return fn
