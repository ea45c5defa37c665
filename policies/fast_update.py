"""The DDPG update in bf16 without autograd, on the CPU: hand-written MLP passes, few kernels.

It computes :meth:`policies.ddpg.DDPGAgent.update`'s step (the same target, losses, one
gradient all-reduce over both networks, one Adam step on the fp32 weights), with the
matrix products in bf16. At the trainer's sizes (batch 256, 4x256 networks, one thread)
the update is a few dozen small products plus many tiny element-wise kernels; autocast
speeds up the products but adds a cast per product and keeps every autograd kernel, so
the step is written out by hand instead:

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
from typing import Callable, NamedTuple, Protocol, Sequence

import torch

from .networks import Actor, Critic, HeadSpec
from .normalizer import Normalizer
from .update_graph import StepSpec, compile_step, heads_backward, heads_forward
from .update_step import GradReduce, Lap, no_lap, reduce_and_step

__all__ = ["PRECISIONS", "cpu_has_fast_bf16", "resolve_precision", "FusedAdamStep", "BF16Update", "UpdatedAgent"]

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


class LossConfig(Protocol):
    """The hyper-parameters the update reads (:class:`policies.ddpg.AgentConfig` has them)."""

    gamma: float
    action_l2: float
    preact_reg: float


class UpdatedAgent(Protocol):
    """What :class:`BF16Update` reads of the agent it updates (:class:`policies.ddpg.DDPGAgent`
    is one): its networks, optimiser, normalisers and the step's constants. A protocol, so this
    module does not import the agent's (which imports this one)."""

    device: torch.device
    obs_dim: int
    goal_dim: int
    act_dim: int
    heads: Sequence[HeadSpec]
    cfg: LossConfig
    actor: Actor
    critic: Critic
    actor_target: Actor
    critic_target: Critic
    opt: torch.optim.Optimizer
    o_norm: Normalizer
    g_norm: Normalizer
    reduce_grads: GradReduce  # averages gradients over the workers
    params: list[torch.Tensor]  # the actor's then the critic's parameters (the optimiser's order)
    target_low: float  # the bounds of the TD target y
    target_high: float


class _ActorPass(NamedTuple):
    """What the actor's forward pass keeps for its backward pass (the actor's rows only)."""

    hs: list[torch.Tensor]  # the hidden layers' outputs (bf16)
    pre: torch.Tensor  # the heads' pre-activations
    pi: torch.Tensor  # the actions
    t: torch.Tensor  # tanh(pre)
    saved: list  # Gram–Schmidt's saved tensors, one tuple per 6D part


class BF16Update:
    """The bf16 update of one agent (see the module doc and :class:`UpdatedAgent`).

    :meth:`mark_targets_stale` must follow every change of the target networks' weights
    (the agent calls it after its Polyak update and after loading).
    """

    def __init__(self, agent: UpdatedAgent, compile: bool = False):
        self.agent = agent
        dev = agent.device
        n = sum(p.numel() for p in agent.params)
        self._w16 = torch.zeros(n + _SLACK, dtype=_BF16, device=dev)
        self._g16 = torch.zeros(n + _SLACK, dtype=_BF16, device=dev)
        flat_buffer = getattr(agent.reduce_grads, "flat_buffer", None)  # (the shared row, where there is one)
        self._g32 = flat_buffer(n, dev) if flat_buffer is not None else torch.zeros(n, dtype=torch.float32, device=dev)
        self.actor = _Net(agent.actor.net, self._w16, self._g32, self._g16, 0)
        self.critic = _Net(agent.critic.net, self._w16, self._g32, self._g16, self.actor.end)
        assert self.actor.params + self.critic.params == agent.params
        self._t16 = torch.zeros(n + _SLACK, dtype=_BF16, device=dev)
        self._actor_t = _Net(agent.actor_target.net, self._t16, self._g32, self._g16, 0)
        self._critic_t = _Net(agent.critic_target.net, self._t16, self._g32, self._g16, self.actor.end)
        self._targets_stale = True
        self._norm_key: tuple | None = None
        self._buf: dict[str, torch.Tensor] = {}
        self._B = -1
        self._orient = agent.actor._orient
        self._rot6d = tuple((h.start, h.stop) for h in agent.heads if h.kind == "rot6d")
        self._adam = FusedAdamStep(agent.opt)
        self._compile = compile  # still to try (cleared after the first attempt)
        self._graph: Callable | None = None  # the compiled passes, for batches of _graph_B rows
        self._graph_B = -1
        # per network (actor, its target, critic, its target): the hidden layers' bf16 weights
        # (views, refreshed in place) and the output layer's fp32 ones
        nets = ((self.actor, agent.actor), (self._actor_t, agent.actor_target), (self.critic, agent.critic),
                (self._critic_t, agent.critic_target))
        self._graph_weights = [a for half, net in nets for a in (half.w16[:-2], net.net[-1].weight, net.net[-1].bias)]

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
        ag, o = self.agent, self.agent.actor._orient
        spec = StepSpec(ag.obs_dim, ag.goal_dim, self._rot6d,
                        (o.start, o.stop) if o is not None else None, ag.cfg.gamma, ag.target_low, ag.target_high,
                        ag.cfg.action_l2, ag.cfg.preact_reg)
        dev = ag.device
        z = lambda *shape: torch.zeros(shape, dtype=torch.float32, device=dev)  # noqa: E731
        example = {"obs": z(B, ag.obs_dim), "obs_next": z(B, ag.obs_dim), "g": z(B, ag.goal_dim),
                   "actions": z(B, ag.act_dim), "rewards": z(B)}
        self._refresh()
        self._graph = compile_step(spec, self._graph_args(example))
        self._graph_B = B if self._graph is not None else -1

    # -- buffers ----------------------------------------------------------------------
    def _buffers(self, B: int) -> dict[str, torch.Tensor]:
        if B == self._B:
            return self._buf
        ag, dev = self.agent, self.agent.device
        in_dim, act = ag.obs_dim + ag.goal_dim, ag.act_dim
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
        ot, gt = self.agent.o_norm._t, self.agent.g_norm._t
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

    def __call__(self, batch: dict[str, torch.Tensor], lap: Lap = no_lap) -> torch.Tensor:
        flush = torch.set_flush_denormal(True)  # subnormals as zero in this thread, during the update only
        try:
            return self._update(batch, lap)
        finally:
            if flush:
                torch.set_flush_denormal(False)

    def _graph_args(self, batch: dict[str, torch.Tensor]) -> tuple:
        """The compiled passes' arguments: the batch, the normalisers' statistics, and
        :attr:`_graph_weights`."""
        return (batch["obs"], batch["obs_next"], batch["g"], batch["actions"], batch["rewards"],
                *self._norm_stats(), *self._graph_weights)

    @torch.no_grad()
    def _update(self, batch: dict[str, torch.Tensor], lap: Lap) -> torch.Tensor:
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
            reduce_and_step(self.agent.params, self.agent.reduce_grads, self._adam.step, lap)
            return stats
        b = self._buffers(B)
        self._refresh()
        self._normalise(batch, b["xin"])
        act = self._actor_forward(batch["actions"], b, B)
        hs_c, q_a, q_pi, y = self._critic_forward(batch["rewards"], b, B)
        critic_loss, actor_loss, reg = self._losses(q_a, q_pi, y, act)
        if n_demo and self.agent.cfg.bc_weight > 0:
            bc, d_bc = self._bc(act.pi[-n_demo:], batch["actions"][-n_demo:], q_a[-n_demo:], q_pi[-n_demo:])
            actor_loss = actor_loss + bc
        lap("update_forward")
        d_pi = self._critic_backward(q_a, y, hs_c, b, B)
        if n_demo and self.agent.cfg.bc_weight > 0:
            d_pi[-n_demo:] += d_bc
        self._actor_backward(act, d_pi, b, B)
        self._set_grads()
        reduce_and_step(self.agent.params, self.agent.reduce_grads, self._adam.step, lap)
        return torch.stack((critic_loss, actor_loss, q_a.mean(), reg))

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
        od = self.agent.obs_dim
        mean, std, lo, hi = self._norm_stats()
        xin[0, :, :od].copy_(batch["obs"])
        xin[1, :, :od].copy_(batch["obs_next"])
        xin[:, :, od:].copy_(batch["g"])
        torch.clamp(xin.sub_(mean).div_(std), lo, hi, out=xin)

    def _actor_forward(self, actions: torch.Tensor, b: dict, B: int) -> _ActorPass:
        """The target actor on ``x2`` (rows ``:B`` of the heads) and the actor on ``x`` (rows
        ``B:``); fills the critics' inputs ``xt = [x2, pi'(x2)]`` and ``xc = [x, a], [x, pi]``."""
        A, in_dim = self.actor, self.agent.obs_dim + self.agent.goal_dim
        xin, xt, xc, pre2, top_a = b["xin"], b["xt"], b["xc"], b["pre"], b["atop"]
        xt[:, :in_dim].copy_(xin[1])
        xc.view(2, B, -1)[:, :, :in_dim].copy_(xin[0])
        xc[:B, in_dim:].copy_(actions)
        self._hidden_forward(self._actor_t.w16, xt[:, :in_dim], top_a)
        last = self.agent.actor_target.net[-1]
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
        ag, C = self.agent, self.critic
        top = b["ctop"][:B]
        self._hidden_forward(self._critic_t.w16, b["xt"], top)
        last = ag.critic_target.net[-1]
        q2 = torch.addmm(last.bias, top, last.weight.t()).squeeze_(-1)
        y = (rewards + ag.cfg.gamma * q2).clamp_(ag.target_low, ag.target_high)
        top_c = b["ctop"]
        hs_c = self._hidden_forward(C.w16, b["xc"], top_c)
        q = torch.addmm(C.params[-1], top_c, C.params[-2].t())
        return hs_c, q[:B, 0], q[B:, 0], y

    def _losses(self, q_a: torch.Tensor, q_pi: torch.Tensor, y: torch.Tensor,
                act: _ActorPass) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(critic_loss, actor_loss, regulariser)``, as :meth:`policies.ddpg.DDPGAgent.actor_loss` defines them."""
        cfg, o = self.agent.cfg, self._orient
        critic_loss = (q_a - y).square().mean()
        reg = cfg.action_l2 * act.pi.square().mean()
        if o is not None and cfg.preact_reg:
            reg = reg + cfg.preact_reg * act.pre[:, o.start : o.stop].square().mean()
        return critic_loss, -q_pi.mean() + reg, reg

    def _bc(self, pi: torch.Tensor, a_demo: torch.Tensor, q_demo: torch.Tensor,
            q_pi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The behaviour-cloning term on the demonstration rows and its gradient in ``pi``:
        ``bc_weight * mean(|pi - a|^2 * [q_demo > q_pi])``, as :func:`policies.ddpg.bc_loss`."""
        cfg = self.agent.cfg
        diff = pi.float() - a_demo.float()
        keep = (q_demo.float() > q_pi.float()).float() if cfg.q_filter else torch.ones_like(q_demo, dtype=torch.float32)
        n = pi.shape[0]
        loss = cfg.bc_weight * (diff.square().sum(-1) * keep).mean()
        return loss, (2.0 * cfg.bc_weight / n) * diff * keep[:, None]

    def _critic_backward(self, q_a: torch.Tensor, y: torch.Tensor, hs_c: list[torch.Tensor], b: dict,
                         B: int) -> torch.Tensor:
        """Back through the critic from d/dq of the critic loss (rows ``:B``) and of
        ``-mean(q_pi)`` (rows ``B:``); returns the actor loss's gradient in ``pi`` (fp32)."""
        C, in_dim = self.critic, self.agent.obs_dim + self.agent.goal_dim
        dq, top_c = b["dq"], b["ctop"]
        torch.mul(q_a - y, 2.0 / B, out=dq[:B, 0])
        dq[B:].fill_(-1.0 / B)
        torch.mm(dq[:B].t(), top_c[:B], out=C.g32[-2])
        torch.sum(dq[:B], 0, out=C.g32[-1])
        d_top = torch.mm(dq, C.params[-2])
        d_first = self._hidden_backward(C, b["xc"], hs_c, top_c, d_top, b, "c", B)
        return torch.mm(d_first[B:], C.w16[0][:, in_dim:]).float()

    def _actor_backward(self, act: _ActorPass, d_pi: torch.Tensor, b: dict, B: int) -> None:
        """Back through the heads in fp32 (the regulariser, Gram–Schmidt, tanh), then the trunk."""
        cfg, A, o = self.agent.cfg, self.actor, self._orient
        in_dim, pi, pre, top_a = self.agent.obs_dim + self.agent.goal_dim, act.pi, act.pre, b["atop"]
        if cfg.action_l2:
            d_pi += (2.0 * cfg.action_l2 / pi.numel()) * pi
        d_pre = heads_backward(d_pi, self._rot6d, act.saved) * (1.0 - act.t * act.t)
        if o is not None and cfg.preact_reg:
            d_pre[:, o.start : o.stop] += (2.0 * cfg.preact_reg / (B * (o.stop - o.start))) * pre[:, o.start : o.stop]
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
        for p, g in zip(self.agent.params, self.actor.g32 + self.critic.g32):
            if p.grad is not g:
                p.grad = g
