"""The DDPG update in bf16 without autograd, on the CPU: hand-written MLP passes, few kernels.

It computes :meth:`policies.ddpg.DDPGAgent.update`'s step (the same target, losses, one
gradient all-reduce over both networks, one Adam step on the fp32 weights), with the
matrix products in bf16. The losses, and the gradients its backward passes start from,
are :mod:`policies.ddpg_loss`'s functions, the ones the fp32 step differentiates. At the
trainer's sizes (batch 256, 4x256 networks, one thread) the update is a few dozen small
products plus many tiny element-wise kernels; autocast speeds up the products but adds a
cast per product and keeps every autograd kernel, so the step is written out by hand instead:

* bf16 copies of the weights, refreshed from the fp32 master weights once per update (the
  targets' copies after each Polyak update or load); fp32 Adam on the fp32 weights.
* The critic evaluates ``Q(x, a)`` (critic loss) and ``Q(x, pi)`` (actor loss) as one batch
  of ``2B`` rows: one product per layer forward and one per layer backward serve both
  losses. Its weight gradients take the first ``B`` rows only, so the actor's path treats
  the critic's weights as constants, as in the fp32 update.
* Hidden layers run in bf16 (fp32 accumulation inside the products); each network's output
  layer, the heads (tanh, Gram–Schmidt), the losses and their first gradients run in fp32
  on the small ``(B, act_dim)`` / ``(B, 1)`` arrays, so ``Q`` and the TD error are not
  rounded to bf16's 8 bits.
* The target actor and the actor share one pass through the heads (``2B`` rows).
* The Adam step calls the fused kernel that ``torch.optim.Adam(fused=True).step`` calls,
  without the optimiser's per-step Python bookkeeping (:class:`FusedAdamStep`): the same
  arithmetic on the same, ordinary Adam state, so checkpoints and resuming are unchanged.
* Subnormal floats are flushed to zero during the update (``torch.set_flush_denormal``, this
  thread, restored afterwards). In training, the Adam moments of parameters whose gradients
  are zero (inactive ReLU units) decay through the subnormal range, and arithmetic on
  subnormals is many times slower on x86; the values flushed are below 1.2e-38, far under
  anything that moves a weight. (The fp32 update leaves them as they are: bit for bit.)
* The fp32 gradients of both networks are one flat buffer, in the optimiser's order. The
  trainer's gradient reducer provides it (``GradReducer.flat_buffer``): with the shared-memory
  reduction it is this worker's row of the mapping, averaged in place, no copy in or out.
* With ``compile=True`` the forward and backward passes are instead one graph built by
  ``torch.compile`` (:mod:`policies.update_graph`: the same step written as a pure function,
  its element-wise work fused by inductor), compiled at the first batch; the weights' bf16
  copies, the gradient average and the Adam step stay as here. Where it cannot compile, the
  hand-written passes below run.
* Inputs, activations and gradients live in buffers allocated once per batch size; the
  products write into them (``out=``). Every buffer is zero-filled and has a zero row (and,
  for an odd width, a zero column) past its end: oneDNN's bf16 products may read one
  element past an odd inner dimension (multiplied by zero padding), and that element must
  not be an uninitialised NaN.
"""

from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import torch

from .ddpg_loss import (LossSettings, actor_loss, actor_loss_grad, bc_loss, bc_loss_grad, critic_loss,
                        critic_loss_grad, regulariser, regulariser_grad, td_target)
from .networks import Actor, Critic
from .normalizer import Normalizer
from .update_graph import StepSpec, compile_step, heads_backward, heads_forward
from .update_step import GradReduce, Lap, no_lap, reduce_and_step

__all__ = ["PRECISIONS", "cpu_has_fast_bf16", "resolve_precision", "FusedAdamStep", "BF16Update"]

PRECISIONS = ("fp32", "bf16", "auto")
_BF16 = torch.bfloat16
_SLACK = 64  # zero elements after each flat bf16 buffer (see the module doc)


def _zeros(rows: int, cols: int, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """A zero ``(rows, cols)`` view with a zero row and an even row stride behind it."""
    return torch.zeros(rows + 1, cols + cols % 2, dtype=dtype, device=device)[:rows, :cols]


def cpuinfo_field(name: str) -> str | None:
    """The first ``name : value`` of ``/proc/cpuinfo`` (``None`` where there is none)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith(name):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


@functools.lru_cache(maxsize=1)
def cpu_has_fast_bf16() -> bool:
    """Whether this CPU multiplies bf16 matrices natively (``amx_bf16`` or ``avx512_bf16``)."""
    flags = set((cpuinfo_field("flags") or "").split())
    return bool(flags & {"amx_bf16", "avx512_bf16"})


def resolve_precision(precision: str, device: torch.device | str) -> str:
    """``"fp32"`` or ``"bf16"`` for a configured ``precision`` on ``device``.

    ``"auto"``: bf16 on a CPU with native bf16 products (:func:`cpu_has_fast_bf16`) and on a
    CUDA device that supports bf16, fp32 otherwise.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision: expected one of {', '.join(PRECISIONS)}, got {precision!r}")
    dev = torch.device(device)
    if precision != "auto":
        if precision == "bf16" and dev.type not in ("cpu", "cuda"):
            raise ValueError(f"precision 'bf16' runs on cpu or cuda, not {dev.type}")
        return precision
    if dev.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    return "bf16" if dev.type == "cpu" and cpu_has_fast_bf16() else "fp32"


def _addmm_relu(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.relu_(torch.addmm(b, x, w.t()))


def _mkldnn_linear_relu(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.ops.mkldnn._linear_pointwise(x, w, b, "relu", [], "")


def _pick_linear_relu() -> Callable:
    """oneDNN's linear with the bias and ReLU fused into the product where this build has
    it (one kernel instead of three), else addmm + relu_."""
    try:
        x, w, b = torch.ones(4, 6, dtype=_BF16), torch.ones(2, 6, dtype=_BF16), -torch.ones(2, dtype=_BF16)
        if torch.equal(_mkldnn_linear_relu(x, w, b), _addmm_relu(x, w, b)):
            return _mkldnn_linear_relu
    except (AttributeError, RuntimeError):
        pass
    return _addmm_relu


_linear_relu = _pick_linear_relu()


class FusedAdamStep:
    """``opt.step()`` of a ``torch.optim.Adam(fused=True)`` as one kernel call per group.

    After a regular step (the first one, and the first after ``opt.load_state_dict``) the
    parameters' ``state["step"]`` counters become views of one tensor (one element each),
    so one ``add_`` advances all of them; then each parameter group is one
    ``torch._fused_adam_`` call with the group's hyper-parameters, the call ``Adam.step``
    makes. The state stays an ordinary Adam state (a regular step or a saved and loaded
    state_dict advances each counter once). Groups with options that path does not take
    (amsgrad, maximize, capturable, differentiable, a tensor lr, not fused) always use
    ``opt.step()``.
    """

    def __init__(self, opt: torch.optim.Optimizer):
        self.opt = opt
        self._steps: list[torch.Tensor] = []
        self._flat: torch.Tensor | None = None
        self._groups: list[tuple] = []

    def _usable(self) -> bool:
        if type(self.opt) is not torch.optim.Adam or getattr(self.opt, "grad_scale", None) is not None:
            return False
        for g in self.opt.param_groups:
            if not g.get("fused") or g["amsgrad"] or g["maximize"] or g["capturable"] or g["differentiable"] \
                    or g.get("decoupled_weight_decay") or isinstance(g["lr"], torch.Tensor):
                return False
        return True

    def _prepare(self) -> None:
        """Make the step counters views of one tensor (after a regular step)."""
        self._flat, self._steps, self._groups = None, [], []
        if not self._usable():
            return
        state = self.opt.state
        params = [p for g in self.opt.param_groups for p in g["params"]]
        if any(p not in state or p.grad is None for p in params):
            return
        old = [state[p]["step"] for p in params]
        flat = torch.stack([s.detach().reshape(()).to(torch.float32) for s in old]).to(old[0].device)
        self._steps = [flat[i] for i in range(len(params))]
        for p, v in zip(params, self._steps):
            state[p]["step"] = v
        self._flat = flat
        i = 0
        for g in self.opt.param_groups:
            ps = list(g["params"])
            self._groups.append((g, ps, [state[p]["exp_avg"] for p in ps], [state[p]["exp_avg_sq"] for p in ps],
                                 self._steps[i : i + len(ps)]))
            i += len(ps)

    def _ready(self) -> bool:
        if self._flat is None or not self._usable():
            return False
        state = self.opt.state
        for g, ps, m, v, steps in self._groups:
            if len(g["params"]) != len(ps) or any(a is not b for a, b in zip(g["params"], ps)):
                return False
            for p, mi, si in zip(ps, m, steps):
                st = state.get(p)
                if st is None or st["step"] is not si or st["exp_avg"] is not mi:
                    return False
        return True

    @torch.no_grad()
    def step(self) -> None:
        if not self._ready():
            self.opt.step()
            self._prepare()
            return
        self._flat.add_(1)
        for g, ps, m, v, steps in self._groups:
            beta1, beta2 = g["betas"]
            torch._fused_adam_(ps, [p.grad for p in ps], m, v, [], steps, lr=g["lr"],
                               beta1=beta1, beta2=beta2, weight_decay=g["weight_decay"], eps=g["eps"],
                               amsgrad=False, maximize=False, grad_scale=None, found_inf=None)


class _Net:
    """One MLP's layers: fp32 master tensors, their bf16 copies (views of a flat buffer)
    and fp32 / bf16 gradient views."""

    def __init__(self, net: torch.nn.Sequential, w16: torch.Tensor, g32: torch.Tensor, g16: torch.Tensor, off: int):
        self.lins = list(net[::2])
        self.params = [t for lin in self.lins for t in (lin.weight, lin.bias)]
        self.w16, self.g32, self.g16 = [], [], []
        start = off
        for p in self.params:
            n = p.numel()
            self.w16.append(w16[off : off + n].view_as(p))
            self.g32.append(g32[off : off + n].view_as(p))
            self.g16.append(g16[off : off + n].view_as(p))
            off += n
        self.end = off
        # Hidden layers' gradients are computed in bf16 (g16), the output layer's in fp32.
        self.bf16_grads = slice(start, off - self.params[-2].numel() - self.params[-1].numel())
        self.widths = [lin.out_features for lin in self.lins[:-1]]

    def refresh(self) -> None:
        """Copy the fp32 weights into their bf16 views (one foreach kernel)."""
        torch._foreach_copy_(self.w16, [p.detach() for p in self.params])


class _ActorPass(NamedTuple):
    """What the actor's forward pass keeps for its backward pass (the actor's rows only)."""

    hs: list[torch.Tensor]  # the hidden layers' outputs (bf16)
    pre: torch.Tensor  # the heads' pre-activations
    pi: torch.Tensor  # the actions
    t: torch.Tensor  # tanh(pre)
    saved: list  # Gram–Schmidt's saved tensors, one tuple per 6D part


class BF16Update:
    """The bf16 update of one agent's networks (see the module doc).

    ``actor``, ``critic`` and their targets are updated with ``opt`` (an Adam over the actor's
    then the critic's parameters) on inputs normalised by ``o_norm`` and ``g_norm``; ``loss``
    holds the losses' constants. ``grad_buffer(numel, device)`` makes the flat fp32 gradient
    buffer (the trainer's ``GradReducer.flat_buffer``: its shared row); ``None``: a buffer of
    its own. :meth:`mark_targets_stale` must follow every change of the target networks'
    weights (the agent calls it after its Polyak update and after loading).
    """

    def __init__(self, actor: Actor, critic: Critic, actor_target: Actor, critic_target: Critic,
                 opt: torch.optim.Optimizer, o_norm: Normalizer, g_norm: Normalizer, loss: LossSettings,
                 grad_buffer: Callable[[int, torch.device], torch.Tensor] | None = None, compile: bool = False):
        self.loss = loss
        self.o_norm, self.g_norm = o_norm, g_norm
        self.obs_dim, self.goal_dim, self.act_dim = o_norm.size, g_norm.size, actor.act_dim
        self._actor_net, self._actor_t_net, self._critic_t_net = actor.net, actor_target.net, critic_target.net
        dev = self.device = actor.net[-1].weight.device
        n = sum(p.numel() for p in list(actor.parameters()) + list(critic.parameters()))
        self._w16 = torch.zeros(n + _SLACK, dtype=_BF16, device=dev)
        self._g16 = torch.zeros(n + _SLACK, dtype=_BF16, device=dev)
        self._g32 = grad_buffer(n, dev) if grad_buffer is not None else torch.zeros(n, dtype=torch.float32, device=dev)
        self.actor = _Net(actor.net, self._w16, self._g32, self._g16, 0)
        self.critic = _Net(critic.net, self._w16, self._g32, self._g16, self.actor.end)
        #: the actor's then the critic's parameters: the flat gradients' order, and the optimiser's
        self.params = self.actor.params + self.critic.params
        opt_params = [p for g in opt.param_groups for p in g["params"]]
        assert len(opt_params) == len(self.params) and all(p is q for p, q in zip(self.params, opt_params))
        self._t16 = torch.zeros(n + _SLACK, dtype=_BF16, device=dev)
        self._actor_t = _Net(actor_target.net, self._t16, self._g32, self._g16, 0)
        self._critic_t = _Net(critic_target.net, self._t16, self._g32, self._g16, self.actor.end)
        self._targets_stale = True
        self._norm_key: tuple | None = None
        self._buf: dict[str, torch.Tensor] = {}
        self._B = -1
        self._orient = actor._orient
        self._rot6d = tuple((h.start, h.stop) for h in actor.heads if h.kind == "rot6d")
        self._adam = FusedAdamStep(opt)
        self._compile = compile  # still to try (cleared after the first attempt)
        self._graph: Callable | None = None  # the compiled passes, for batches of _graph_B rows
        self._graph_B = -1
        # per network (actor, its target, critic, its target): the hidden layers' bf16 weights
        # (views, refreshed in place) and the output layer's fp32 ones
        nets = ((self.actor, actor.net), (self._actor_t, actor_target.net), (self.critic, critic.net),
                (self._critic_t, critic_target.net))
        self._graph_weights = [a for half, net in nets for a in (half.w16[:-2], net[-1].weight, net[-1].bias)]

    def mark_targets_stale(self) -> None:
        self._targets_stale = True

    @property
    def compiled(self) -> bool:
        """Whether the passes run as the compiled graph (after :meth:`prepare`)."""
        return self._graph is not None

    def prepare(self, B: int) -> None:
        """Compile the passes for batches of ``B`` rows, if asked and not tried yet (the
        trainer calls this before its clock starts; otherwise the first update does)."""
        if not self._compile:
            return
        self._compile = False
        o = self._orient
        spec = StepSpec(self.obs_dim, self.goal_dim, self._rot6d, (o.start, o.stop) if o is not None else None,
                        self.loss)
        z = lambda *shape: torch.zeros(shape, dtype=torch.float32, device=self.device)  # noqa: E731
        example = {"obs": z(B, self.obs_dim), "obs_next": z(B, self.obs_dim), "g": z(B, self.goal_dim),
                   "actions": z(B, self.act_dim), "rewards": z(B)}
        self._refresh()
        self._graph = compile_step(spec, self._graph_args(example))
        self._graph_B = B if self._graph is not None else -1

    # -- buffers ----------------------------------------------------------------------
    def _buffers(self, B: int) -> dict[str, torch.Tensor]:
        if B == self._B:
            return self._buf
        dev = self.device
        in_dim, act = self.obs_dim + self.goal_dim, self.act_dim
        e16 = functools.partial(_zeros, dtype=_BF16, device=dev)
        e32 = functools.partial(_zeros, dtype=torch.float32, device=dev)
        b = {
            "xin": e32(2 * B, in_dim).view(2, B, in_dim),  # normalised [obs, g] and [obs_next, g]
            "xc": e16(2 * B, in_dim + act),  # critic input: [x, a] rows, then [x, pi] rows
            "xt": e16(B, in_dim + act),  # target critic input [x2, pi'(x2)]
            "dq": e32(2 * B, 1),
            "pre": e32(2 * B, act),  # pre-activations of the target actor (rows :B) and actor
        }
        for name, net, rows in (("a", self.actor, B), ("c", self.critic, 2 * B)):
            for i, w in enumerate(net.widths):
                b[f"{name}d{i}"] = e16(rows, w)  # gradients of the relu outputs
            b[f"{name}top"] = e32(rows, net.widths[-1])  # last hidden layer in fp32
        self._buf, self._B = b, B
        return b

    def _norm_stats(self) -> tuple[torch.Tensor, ...]:
        """``(mean, std, lo, hi)`` over ``[obs, goal]``, rebuilt when a normaliser changes."""
        ot, gt = self.o_norm._t, self.g_norm._t
        if self._norm_key is None or self._norm_key[0] is not ot or self._norm_key[1] is not gt:
            stats = tuple(torch.cat((ot[k], gt[k])) for k in ("mean", "std", "lo", "hi"))
            self._norm_key = (ot, gt, stats)
        return self._norm_key[2]

    # -- passes -----------------------------------------------------------------------
    @staticmethod
    def _hidden_forward(w16: list[torch.Tensor], x: torch.Tensor, top: torch.Tensor) -> list[torch.Tensor]:
        """The ReLU layers in bf16 on ``x``; returns their outputs (the last one also copied,
        in fp32, into ``top``)."""
        hs, h = [], x
        for i in range(len(w16) // 2 - 1):
            h = _linear_relu(h, w16[2 * i], w16[2 * i + 1])
            hs.append(h)
        top.copy_(h)
        return hs

    @staticmethod
    def _hidden_backward(net: _Net, x: torch.Tensor, hs: list[torch.Tensor], top: torch.Tensor,
                         d_top: torch.Tensor, b: dict, name: str, wrows: int) -> torch.Tensor:
        """Back through the ReLU layers (outputs ``hs``; ``top`` the last in fp32) from
        ``d_top``, the fp32 gradient of the last one (all rows). Weight gradients use the
        first ``wrows`` rows; returns the gradient of the first layer's pre-activations
        (all rows, bf16)."""
        L = len(hs)
        d = b[f"{name}d{L - 1}"]
        torch.ops.aten.threshold_backward.grad_input(d_top, top, 0, grad_input=d_top)
        d.copy_(d_top)
        for i in range(L - 1, -1, -1):
            inp = hs[i - 1] if i > 0 else x
            torch.mm(d[:wrows].t(), inp[:wrows], out=net.g16[2 * i])
            torch.sum(d[:wrows], 0, out=net.g16[2 * i + 1])
            if i > 0:
                prev = b[f"{name}d{i - 1}"]
                torch.mm(d, net.w16[2 * i], out=prev)
                torch.ops.aten.threshold_backward.grad_input(prev, hs[i - 1], 0, grad_input=prev)
                d = prev
        return d

    def __call__(self, batch: dict[str, torch.Tensor], reduce_grads: GradReduce, lap: Lap = no_lap) -> torch.Tensor:
        """One step on ``batch``; ``reduce_grads`` averages the gradients over the workers."""
        flush = torch.set_flush_denormal(True)  # subnormals as zero in this thread, during the update only
        try:
            return self._update(batch, reduce_grads, lap)
        finally:
            if flush:
                torch.set_flush_denormal(False)

    def _graph_args(self, batch: dict[str, torch.Tensor]) -> tuple:
        """The compiled passes' arguments: the batch, the normalisers' statistics, and
        :attr:`_graph_weights`."""
        return (batch["obs"], batch["obs_next"], batch["g"], batch["actions"], batch["rewards"],
                *self._norm_stats(), *self._graph_weights)

    @torch.no_grad()
    def _update(self, batch: dict[str, torch.Tensor], reduce_grads: GradReduce, lap: Lap) -> torch.Tensor:
        """The step in its passes: forward (actors, target, critic, losses), backward (critic,
        then actor), the gradient average and Adam; the statistics of
        :meth:`policies.ddpg.DDPGAgent.update`. The compiled graph does both passes at once
        (timed as ``update_forward``)."""
        B = batch["obs"].shape[0]
        n_demo = int(batch.get("n_demo", 0))
        self.prepare(B)
        if B == self._graph_B and not n_demo:  # (the graph has no behaviour-cloning term)
            self._refresh()
            flat, stats = self._graph(*self._graph_args(batch))
            self._g32.copy_(flat)
            self._point_grads()
            lap("update_forward")
            reduce_and_step(self.params, reduce_grads, self._adam.step, lap)
            return stats
        b = self._buffers(B)
        self._refresh()
        self._normalise(batch, b["xin"])
        act = self._actor_forward(batch["actions"], b, B)
        hs_c, q_a, q_pi, y = self._critic_forward(batch["rewards"], b, B)
        c_loss, a_loss, reg = self._losses(q_a, q_pi, y, act)
        bc_rows = n_demo if self.loss.bc_weight > 0 else 0
        if bc_rows:
            bc, d_bc = self._bc(act.pi[-bc_rows:], batch["actions"][-bc_rows:], q_a[-bc_rows:], q_pi[-bc_rows:])
            a_loss = a_loss + bc
        lap("update_forward")
        d_pi = self._critic_backward(q_a, q_pi, y, hs_c, b, B)
        if bc_rows:
            d_pi[-bc_rows:] += d_bc
        self._actor_backward(act, d_pi, b, B)
        self._set_grads()
        reduce_and_step(self.params, reduce_grads, self._adam.step, lap)
        return torch.stack((c_loss, a_loss, q_a.mean(), reg))

    def _refresh(self) -> None:
        """The bf16 copies of the weights (of the targets only after they changed)."""
        self.actor.refresh()
        self.critic.refresh()
        if self._targets_stale:
            self._actor_t.refresh()
            self._critic_t.refresh()
            self._targets_stale = False

    def _normalise(self, batch: dict[str, torch.Tensor], xin: torch.Tensor) -> None:
        """Normalised ``[obs, g]`` (``xin[0]``) and ``[obs_next, g]`` (``xin[1]``), as the fp32 update."""
        od = self.obs_dim
        mean, std, lo, hi = self._norm_stats()
        xin[0, :, :od].copy_(batch["obs"])
        xin[1, :, :od].copy_(batch["obs_next"])
        xin[:, :, od:].copy_(batch["g"])
        torch.clamp(xin.sub_(mean).div_(std), lo, hi, out=xin)

    def _actor_forward(self, actions: torch.Tensor, b: dict, B: int) -> _ActorPass:
        """The target actor on ``x2`` (rows ``:B`` of the heads) and the actor on ``x`` (rows
        ``B:``); fills the critics' inputs ``xt = [x2, pi'(x2)]`` and ``xc = [x, a], [x, pi]``."""
        A, in_dim = self.actor, self.obs_dim + self.goal_dim
        xin, xt, xc, pre2, top_a = b["xin"], b["xt"], b["xc"], b["pre"], b["atop"]
        xt[:, :in_dim].copy_(xin[1])
        xc.view(2, B, -1)[:, :, :in_dim].copy_(xin[0])
        xc[:B, in_dim:].copy_(actions)
        self._hidden_forward(self._actor_t.w16, xt[:, :in_dim], top_a)
        last = self._actor_t_net[-1]
        torch.addmm(last.bias, top_a, last.weight.t(), out=pre2[:B])
        hs_a = self._hidden_forward(A.w16, xc[:B, :in_dim], top_a)
        torch.addmm(A.params[-1], top_a, A.params[-2].t(), out=pre2[B:])
        pi2, t, saved = heads_forward(pre2, self._rot6d)
        act = _ActorPass(hs_a, pre2[B:], pi2[B:], t[B:], [tuple(x[B:] for x in s) for s in saved])
        xt[:, in_dim:].copy_(pi2[:B])
        xc[B:, in_dim:].copy_(act.pi)
        return act

    def _critic_forward(self, rewards: torch.Tensor, b: dict,
                        B: int) -> tuple[list[torch.Tensor], torch.Tensor, torch.Tensor, torch.Tensor]:
        """The target ``y = r + gamma Q'(x2, pi'(x2))``, clipped, and the critic on ``[x, a]``
        (rows ``:B``) and ``[x, pi]`` (rows ``B:``) at once: ``(hidden outputs, q_a, q_pi, y)``."""
        C, L = self.critic, self.loss
        top = b["ctop"][:B]
        self._hidden_forward(self._critic_t.w16, b["xt"], top)
        last = self._critic_t_net[-1]
        q2 = torch.addmm(last.bias, top, last.weight.t()).squeeze_(-1)
        y = td_target(rewards, q2, L.gamma, L.target_low, L.target_high)
        top_c = b["ctop"]
        hs_c = self._hidden_forward(C.w16, b["xc"], top_c)
        q = torch.addmm(C.params[-1], top_c, C.params[-2].t())
        return hs_c, q[:B, 0], q[B:, 0], y

    def _orient_pre(self, pre: torch.Tensor) -> torch.Tensor | None:
        """The orientation head's columns of the pre-activations ``pre`` (``None``: no such head)."""
        o = self._orient
        return pre[:, o.start : o.stop] if o is not None else None

    def _losses(self, q_a: torch.Tensor, q_pi: torch.Tensor, y: torch.Tensor,
                act: _ActorPass) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(critic_loss, actor_loss, regulariser)`` (:mod:`policies.ddpg_loss`)."""
        L = self.loss
        reg = regulariser(act.pi, self._orient_pre(act.pre), L.action_l2, L.preact_reg)
        return critic_loss(q_a, y), actor_loss(q_pi, reg), reg

    def _bc(self, pi: torch.Tensor, a_demo: torch.Tensor, q_demo: torch.Tensor,
            q_pi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The behaviour-cloning term on the demonstration rows and its gradient in ``pi``
        (:func:`policies.ddpg_loss.bc_loss`, weighted by ``bc_weight``)."""
        L = self.loss
        return (bc_loss(pi, a_demo, q_demo, q_pi, L.q_filter, L.bc_weight),
                bc_loss_grad(pi, a_demo, q_demo, q_pi, L.q_filter, L.bc_weight))

    def _critic_backward(self, q_a: torch.Tensor, q_pi: torch.Tensor, y: torch.Tensor, hs_c: list[torch.Tensor],
                         b: dict, B: int) -> torch.Tensor:
        """Back through the critic from d/dq of the critic loss (rows ``:B``) and of the actor
        loss (rows ``B:``); returns the actor loss's gradient in ``pi`` (fp32)."""
        C, in_dim = self.critic, self.obs_dim + self.goal_dim
        dq, top_c = b["dq"], b["ctop"]
        dq[:B, 0] = critic_loss_grad(q_a, y)
        dq[B:, 0] = actor_loss_grad(q_pi)
        torch.mm(dq[:B].t(), top_c[:B], out=C.g32[-2])
        torch.sum(dq[:B], 0, out=C.g32[-1])
        d_top = torch.mm(dq, C.params[-2])
        d_first = self._hidden_backward(C, b["xc"], hs_c, top_c, d_top, b, "c", B)
        return torch.mm(d_first[B:], C.w16[0][:, in_dim:]).float()

    def _actor_backward(self, act: _ActorPass, d_pi: torch.Tensor, b: dict, B: int) -> None:
        """Back through the heads in fp32 (the regulariser, Gram–Schmidt, tanh), then the trunk."""
        L, A, o = self.loss, self.actor, self._orient
        in_dim, top_a = self.obs_dim + self.goal_dim, b["atop"]
        d_pi_reg, d_pre_reg = regulariser_grad(act.pi, self._orient_pre(act.pre), L.action_l2, L.preact_reg)
        if d_pi_reg is not None:
            d_pi += d_pi_reg
        d_pre = heads_backward(d_pi, self._rot6d, act.saved) * (1.0 - act.t * act.t)
        if d_pre_reg is not None:
            d_pre[:, o.start : o.stop] += d_pre_reg
        torch.mm(d_pre.t(), top_a, out=A.g32[-2])
        torch.sum(d_pre, 0, out=A.g32[-1])
        self._hidden_backward(A, b["xc"][:B, :in_dim], act.hs, top_a, torch.mm(d_pre, A.params[-2]), b, "a", B)

    def _set_grads(self) -> None:
        """The fp32 gradients (the bf16 ones widened) as the parameters' ``.grad``."""
        for net in (self.actor, self.critic):
            self._g32[net.bf16_grads].copy_(self._g16[net.bf16_grads])
        self._point_grads()

    def _point_grads(self) -> None:
        """The parameters' ``.grad`` as their views of the flat fp32 gradients."""
        for p, g in zip(self.params, self.actor.g32 + self.critic.g32):
            if p.grad is not g:
                p.grad = g
