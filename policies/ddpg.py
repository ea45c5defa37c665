"""DDPG agent for goal-conditioned tasks (the learning side of HER / Dext-Gen).

One optimisation step (:meth:`DDPGAgent.update`), on a HER batch:

1. ``y = r + gamma * Q'(o', g, pi'(o', g))``, clipped to ``target_clip``
   (default ``[-1/(1-gamma), 0]`` for rewards in ``{-1, 0}``; the paper's ``[-200, 200]``
   is ``target_clip: [-200, 200]``).
2. Critic loss ``(Q(o, g, a) - y)^2``.
3. Actor loss ``-Q(o, g, pi(o, g)) + action_l2 * mean(pi^2) + preact_reg * mean(z^2)``
   where ``pi`` is in normalised action units (``a / max_action``) and ``z`` are the
   orientation head's pre-activations (keeps ``tanh`` out of saturation, paper
   appendix C). As in HER baselines both losses use the same networks; the actor's
   path through the critic treats the critic's weights as constants.
   The losses are :mod:`policies.ddpg_loss`'s functions (with their constants in
   :class:`~policies.ddpg_loss.LossSettings`, :attr:`DDPGAgent.loss`), which the bf16 steps share.
4. One backward pass, gradients averaged over workers (one call of the agent's gradient
   reducer, ``grad_reducer``: the trainer's :class:`policies.distributed.GradReducer`), one
   Adam step (two parameter groups: ``lr_actor``, ``lr_critic``).

``precision`` picks how the step is computed: ``"fp32"`` (autograd in fp32), ``"bf16"``
(on a CPU: :mod:`policies.fast_update`, the same step hand-written with bf16 products and
fp32 master weights and Adam; on CUDA: the fp32 step under bf16 autocast) or ``"auto"``
(the default: bf16 where the device multiplies bf16 natively, see
:func:`policies.fast_update.resolve_precision`). ``compile`` (default on) runs that CPU bf16
step's passes as one ``torch.compile`` graph (:mod:`policies.update_graph`).

Target networks follow with a Polyak update ``theta' <- (1 - tau) theta' + tau theta``
(:meth:`DDPGAgent.soft_update`, once per cycle).

Exploration (:meth:`DDPGAgent.act`): with probability ``random_eps`` a uniform random
action in ``[-1, 1]``, otherwise ``pi`` plus noise of size ``noise_eps`` (``noise_type``:
Gaussian by default, uniform or Ornstein–Uhlenbeck, :mod:`policies.noise`), clipped to ``[-1, 1]``.
``head_noise`` scales both for the named heads: a head with scale ``s`` gets ``s`` times the
noise, and in a random action moves the share ``s`` of the way from ``pi`` to the random values
(``{"hand": 0}`` explores with the arm alone and keeps the hand's command). For a
6D orientation head the noisy (or random) 6D vector is re-orthonormalised by
Gram–Schmidt so the env always receives a valid rotation.

Actions are produced in normalised units and mapped affinely to the env's Box bounds;
a 6D orientation part must have bounds ``[-1, 1]`` (it is a pair of unit vectors).
"""

from __future__ import annotations

import copy
import math
from contextlib import nullcontext
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import torch

from . import distributed as D
from .checks import FieldChecks
from .ddpg_loss import LossSettings, actor_loss, bc_loss, critic_loss, regulariser, td_target
from .fast_update import PRECISIONS, BF16Update, resolve_precision
from .noise import NOISE_TYPES, ParameterNoise, make_noise
from .host_actor import HostActor
from .networks import Actor, Critic, HeadSpec
from .normalizer import Normalizer
from .update_step import GradReduce, no_lap, reduce_and_step

__all__ = ["AgentConfig", "DDPGAgent", "LR_SCHEDULES", "lr_scale"]

LR_SCHEDULES = ("constant", "cosine")


def lr_scale(schedule: str, final: float, epoch: int, epochs: int, start: float = 0.0) -> float:
    """The factor on both learning rates in ``epoch`` (0-based) of ``epochs``: 1 throughout for
    ``"constant"``; for ``"cosine"`` 1 up to the share ``start`` of the epochs, ``final`` at the
    last, half a cosine between."""
    if schedule == "constant" or epochs <= 1:
        return 1.0
    first = start * (epochs - 1)
    t = min(max((epoch - first) / (epochs - 1 - first), 0.0), 1.0)
    return final + (1.0 - final) * 0.5 * (1.0 + math.cos(math.pi * t))


@dataclass
class AgentConfig:
    """Hyper-parameters of the agent (paper defaults); the trainer's config holds one as
    ``TrainConfig.agent``, whose flat YAML keys are these fields' names."""

    hidden: Sequence[int] = field(default_factory=lambda: [256, 256, 256, 256])
    lr_actor: float = 1e-3
    lr_critic: float = 1e-3
    #: ``"constant"`` (the paper's) or ``"cosine"``: both learning rates fall along half a cosine
    #: from their value at the share ``lr_decay_start`` of the epochs to ``lr_final`` times it at
    #: the last (``epochs``), so late updates move the policy less (:func:`lr_scale`)
    lr_schedule: str = "constant"
    lr_final: float = 0.1
    lr_decay_start: float = 0.0
    gamma: float = 0.98
    polyak_tau: float = 0.05
    target_clip: Sequence[float] | str | None = "auto"  # "auto" = [-1/(1-gamma), 0]
    action_l2: float = 0.0
    """L2 on the actor's actions (normalised units). 0 as in the authors' code (dextgen): a
    penalty on every output pulls an absolute gripper command toward half-closed."""
    preact_reg: float = 1.0
    """L2 on the orientation head's pre-activations, the authors' ``action_norm`` (1.0): keeps
    tanh out of saturation and the two 6D columns from turning parallel."""
    noise_eps: float = 0.2
    #: ``"gaussian"`` (the paper's), ``"uniform"`` or ``"ou"`` (Ornstein–Uhlenbeck, correlated
    #: over ``1 / ou_theta`` steps): :mod:`policies.noise`
    noise_type: str = "gaussian"
    ou_theta: float = 0.15
    random_eps: float = 0.3
    #: head name -> share of the exploration it gets, in [0, 1] (default 1 for every head):
    #: the noise times it, a random action's values blended by it with the actor's
    head_noise: dict = field(default_factory=dict)
    #: the weight of the behaviour-cloning loss on demonstration rows (Nair et al. 2018; only
    #: where a batch carries demonstrations, :mod:`policies.demos`)
    bc_weight: float = 1.0
    #: clone a demonstrated action only where the critic rates it above the actor's (the Q-filter)
    q_filter: bool = True
    clip_obs: float = 5.0
    norm_eps: float = 0.01
    #: ``"fp32"``, ``"bf16"`` or ``"auto"`` (bf16 where the device multiplies bf16 natively).
    precision: str = "auto"
    #: bf16 on a CPU: run the update's forward and backward passes as one graph compiled by
    #: ``torch.compile`` (:mod:`policies.update_graph`); the hand-written passes where it cannot.
    compile: bool = True

    def problems(self) -> list[tuple[str, str]]:
        """What is out of range: ``(field, "field 'x' expected ..., got ...")`` per field."""
        c = FieldChecks(self)
        c.positive("lr_actor", "lr_critic", "clip_obs", "norm_eps")
        c.non_negative("noise_eps", "action_l2", "preact_reg", "bc_weight")
        c.numbers(["gamma"], lambda v: 0 < v < 1, "a number with 0 < gamma < 1")
        c.numbers(["polyak_tau"], lambda v: 0 < v <= 1, "a number with 0 < polyak_tau <= 1")
        c.numbers(["ou_theta"], lambda v: 0 < v <= 1, "a number with 0 < ou_theta <= 1")
        c.probability("random_eps")
        c.one_of("lr_schedule", LR_SCHEDULES)
        c.numbers(["lr_final"], lambda v: 0 < v <= 1, "a number with 0 < lr_final <= 1")
        c.numbers(["lr_decay_start"], lambda v: 0 <= v < 1, "a number with 0 <= lr_decay_start < 1")
        hn = self.head_noise
        if not isinstance(hn, dict) or any(
                not isinstance(k, str) or isinstance(v, bool) or not isinstance(v, (int, float))
                or not 0.0 <= float(v) <= 1.0 for k, v in hn.items()):
            c.bad("head_noise", "a mapping of head names to shares in [0, 1], e.g. {hand: 0.0}")
        c.one_of("precision", PRECISIONS)
        c.one_of("noise_type", NOISE_TYPES)
        c.flags("q_filter", "compile")
        hidden = self.hidden
        if (not isinstance(hidden, (list, tuple)) or not hidden
                or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in hidden)):
            c.bad("hidden", "a non-empty list of layer widths >= 1")
        tc = self.target_clip
        if tc is not None and not (isinstance(tc, str) and tc.lower() in ("auto", "none")):
            ok = isinstance(tc, (list, tuple)) and len(tc) == 2
            if ok:
                try:
                    lo, hi = float(tc[0]), float(tc[1])
                    ok = lo < hi and not math.isnan(lo) and not math.isnan(hi)
                except (TypeError, ValueError):
                    ok = False
            if not ok:
                c.bad("target_clip", "'auto', null or [low, high] with low < high")
        return c.problems

    def target_bounds(self) -> tuple[float, float]:
        tc = self.target_clip
        if tc is None or (isinstance(tc, str) and tc.lower() == "none"):
            return (-float("inf"), float("inf"))
        if isinstance(tc, str):
            if tc.lower() != "auto":
                raise ValueError(f"target_clip: expected 'auto', null or [low, high], got {tc!r}")
            return (-1.0 / (1.0 - self.gamma), 0.0)
        lo, hi = tc
        return (float(lo), float(hi))

    def loss_settings(self) -> LossSettings:
        """The constants of the update's losses (:mod:`policies.ddpg_loss`)."""
        lo, hi = self.target_bounds()
        return LossSettings(gamma=float(self.gamma), target_low=lo, target_high=hi,
                            action_l2=float(self.action_l2), preact_reg=float(self.preact_reg),
                            bc_weight=float(self.bc_weight), q_filter=bool(self.q_filter))


def head_noise_scale(heads: Sequence[HeadSpec], shares: dict) -> np.ndarray | None:
    """Per action entry, the share of the exploration ``shares`` gives its head (1 where it
    names none); ``None`` where every share is 1 (exploration as without ``head_noise``). A
    name that is no head of the actor is refused, naming the heads."""
    names = [h.name for h in heads]
    unknown = sorted(set(shares) - set(names))
    if unknown:
        raise ValueError(f"head_noise: {', '.join(map(repr, unknown))} is no head of this env's action; "
                         f"its heads: {', '.join(names)}")
    if all(float(v) == 1.0 for v in shares.values()):
        return None
    scale = np.ones(heads[-1].stop, np.float32)
    for h in heads:
        scale[h.start:h.stop] = float(shares.get(h.name, 1.0))
    return scale


def _make_adam(groups: list[dict]) -> torch.optim.Optimizer:
    try:
        return torch.optim.Adam(groups, fused=True)
    except (RuntimeError, TypeError, ValueError):  # fused not supported on this device/build
        return torch.optim.Adam(groups, foreach=True)


class DDPGAgent:
    """Actor, critic, their targets, optimisers and the observation / goal normalisers."""

    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        heads: Sequence[HeadSpec],
        action_low: np.ndarray,
        action_high: np.ndarray,
        config: AgentConfig | None = None,
        obs_raw_indices: Sequence[int] | np.ndarray | None = None,
        goal_raw_indices: Sequence[int] | np.ndarray | None = None,
        device: str | torch.device = "cpu",
        grad_reducer: GradReduce | None = None,
    ):
        self.cfg = config or AgentConfig()
        #: Averages the gradients over the workers, once per update (the trainer's
        #: :class:`policies.distributed.GradReducer`; by default the process group's all_reduce).
        self.reduce_grads: GradReduce = grad_reducer or D.all_reduce_grads
        self.device = torch.device(device)
        self.obs_dim, self.goal_dim = int(obs_dim), int(goal_dim)
        self.heads = list(heads)
        self.act_dim = self.heads[-1].stop
        in_dim = self.obs_dim + self.goal_dim
        hidden = list(self.cfg.hidden)
        self.actor = Actor(in_dim, self.heads, hidden).to(self.device)
        self.critic = Critic(in_dim, self.act_dim, hidden).to(self.device)
        D.broadcast_module(self.actor)
        D.broadcast_module(self.critic)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        # One Adam with two parameter groups (one fused kernel call per step).
        #: the actor's then the critic's parameters: the optimiser's order, and the update's
        self.params = list(self.actor.parameters()) + list(self.critic.parameters())
        self.opt = _make_adam(
            [
                {"params": list(self.actor.parameters()), "lr": self.cfg.lr_actor},
                {"params": list(self.critic.parameters()), "lr": self.cfg.lr_critic},
            ],
        )
        self.o_norm = Normalizer(obs_dim, self.cfg.norm_eps, self.cfg.clip_obs, obs_raw_indices, self.device)
        self.g_norm = Normalizer(goal_dim, self.cfg.norm_eps, self.cfg.clip_obs, goal_raw_indices, self.device)
        self._host = HostActor(self.actor, self.o_norm, self.g_norm) if self.device.type == "cpu" else None
        self.noise = make_noise(self.cfg.noise_type, self.cfg.noise_eps, self.cfg.ou_theta)
        if isinstance(self.noise, ParameterNoise) and self._host is None:
            raise ValueError("noise_type 'parameter' perturbs the numpy actor of CPU rollouts: it needs device 'cpu', "
                             f"got {self.device.type!r}")
        self._perturbed: list | None = None  #: this episode's perturbed actor weights (noise_type 'parameter')
        self.noise_scale = head_noise_scale(self.heads, self.cfg.head_noise)
        self._set_action_bounds(action_low, action_high)
        #: the losses' constants (both updates read these, not ``cfg``)
        self.loss = self.cfg.loss_settings()
        self.target_low, self.target_high = self.loss.target_low, self.loss.target_high  #: the TD target's clip
        self.precision = resolve_precision(self.cfg.precision, self.device)
        self._fast = None
        if self.precision == "bf16" and self.device.type == "cpu":
            self._fast = BF16Update(self.actor, self.critic, self.actor_target, self.critic_target, self.opt,
                                    self.o_norm, self.g_norm, self.loss,
                                    grad_buffer=getattr(self.reduce_grads, "flat_buffer", None),
                                    compile=bool(self.cfg.compile))

    # -- actions ----------------------------------------------------------------------
    def _set_action_bounds(self, low: np.ndarray, high: np.ndarray) -> None:
        low = np.broadcast_to(np.asarray(low, np.float64), (self.act_dim,)).copy()
        high = np.broadcast_to(np.asarray(high, np.float64), (self.act_dim,)).copy()
        finite = np.isfinite(low) & np.isfinite(high)
        self.action_scale = np.where(finite, (high - low) / 2.0, 1.0).astype(np.float32)
        self.action_offset = np.where(finite, (high + low) / 2.0, 0.0).astype(np.float32)
        for h in self.heads:
            if h.kind == "rot6d":
                sl = slice(h.start, h.stop)
                if not (np.allclose(self.action_scale[sl], 1.0) and np.allclose(self.action_offset[sl], 0.0)):
                    raise ValueError(
                        f"action space bounds of the 6D orientation part [{h.start}, {h.stop}) must be "
                        f"[-1, 1]; got low={low[sl].tolist()} high={high[sl].tolist()}"
                    )

    def to_env_action(self, a: np.ndarray) -> np.ndarray:
        """Normalised action ``[-1, 1]`` -> env units."""
        return a * self.action_scale + self.action_offset

    def _input(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return torch.cat((self.o_norm.normalize_torch(obs), self.g_norm.normalize_torch(goal)), dim=-1)

    @torch.no_grad()
    def act(
        self,
        obs: np.ndarray,
        goal: np.ndarray,
        explore: bool = False,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """Actions in normalised units for a batch ``obs (n, obs_dim)``, ``goal (n, goal_dim)``.

        On the CPU in numpy (:class:`~policies.host_actor.HostActor`: the same arithmetic
        without torch's per-operation overhead, which dominates a rollout's small batches)."""
        if explore and rng is None:
            raise ValueError("act(explore=True) needs an rng")
        if self._host is not None:
            a = self._host(obs, goal)
            if not explore:
                return a
            if isinstance(self.noise, ParameterNoise):
                if self._perturbed is None:
                    raise RuntimeError("noise_type 'parameter': call reset_noise(n, rng) at each episode start")
                a_pert = self._host(obs, goal, self._perturbed)
                self.noise.observe(a, a_pert)
                noise = a_pert - a  # the perturbed actor's actions, as a noise head_noise can scale
            else:
                noise = self.noise.sample(rng, a.shape[0], self.act_dim)
            return self._host.explore(a, self.cfg.noise_eps, self.cfg.random_eps, rng, noise=noise,
                                      scale=self.noise_scale)
        o = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        g = torch.as_tensor(np.asarray(goal, np.float32), device=self.device)
        a = self.actor(self._input(o, g))
        if explore:
            n = a.shape[0]
            noise = torch.as_tensor(self.noise.sample(rng, n, self.act_dim), dtype=a.dtype, device=a.device)
            rand = torch.as_tensor(rng.uniform(-1.0, 1.0, (n, self.act_dim)), dtype=a.dtype, device=a.device)
            use_rand = torch.as_tensor(rng.random(n) < self.cfg.random_eps, device=a.device)
            if self.noise_scale is not None:
                s = torch.as_tensor(self.noise_scale, dtype=a.dtype, device=a.device)
                noise, rand = s * noise, a + s * (rand - a)
            a = torch.where(use_rand[:, None], rand, a + noise)
            a = self.actor.project(a)
        return a.cpu().numpy()

    def reset_noise(self, n: int, rng: np.random.Generator | None = None) -> None:
        """New episodes in ``n`` envs: correlated noise (``noise_type: ou``) starts afresh; the
        parameter noise adapts its scale to the last episodes and perturbs the actor anew
        (drawn from ``rng``, which it needs)."""
        if isinstance(self.noise, ParameterNoise):
            if rng is None:
                raise ValueError("noise_type 'parameter': reset_noise needs the rollout's rng")
            self.noise.adapt()
            self._perturbed = self.noise.perturb(self._host.layers(), rng)
        else:
            self.noise.reset(n, self.act_dim)

    # -- learning ---------------------------------------------------------------------
    def batch_to_torch(self, batch: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """The arrays the update reads, as tensors; where the batch ends in demonstrations,
        ``n_demo`` (how many rows) passes through as an int."""
        keys = ("obs", "obs_next", "g", "actions", "rewards")
        out = {k: torch.as_tensor(batch[k], device=self.device) for k in keys}
        if batch.get("n_demo"):
            out["n_demo"] = int(batch["n_demo"])
        return out

    @property
    def update_compiled(self) -> bool:
        """Whether the update runs as the compiled bf16 graph (after :meth:`prepare_update`)."""
        return self._fast is not None and self._fast.compiled

    def prepare_update(self, batch_size: int) -> None:
        """Build what the update needs for batches of ``batch_size`` (the compiled bf16
        graph, where ``compile`` asks for one), so that the first update does not."""
        if self._fast is not None:
            self._fast.prepare(batch_size)

    def update(self, batch: dict[str, torch.Tensor], timer=None) -> torch.Tensor:
        """One critic step and one actor step. Returns a detached tensor
        ``[critic_loss, actor_loss, mean_q, regulariser]`` (no host sync).

        ``timer`` (a :class:`policies.timing.PhaseTimer`, optional) gets the step's phases:
        ``update_forward``, ``update_backward``, ``grad_average``, ``optimizer``.
        """
        lap = no_lap
        if timer is not None:
            timer.mark()
            lap = timer.lap
        n_demo = int(batch.get("n_demo", 0))
        if self._fast is not None:  # (with demonstrations: its hand-written passes, which add the BC term)
            return self._fast(batch, self.reduce_grads, lap)
        L = self.loss
        mixed = torch.autocast(self.device.type, dtype=torch.bfloat16) if self.precision == "bf16" else nullcontext()
        with mixed:  # bf16 autocast on CUDA (on a CPU the bf16 update is self._fast)
            g = self.g_norm.normalize_torch(batch["g"])
            x = torch.cat((self.o_norm.normalize_torch(batch["obs"]), g), dim=-1)
            x2 = torch.cat((self.o_norm.normalize_torch(batch["obs_next"]), g), dim=-1)

            with torch.no_grad():
                q2 = self.critic_target(x2, self.actor_target(x2))
                y = td_target(batch["rewards"], q2, L.gamma, L.target_low, L.target_high)

            # Critic and actor losses on the same (pre-update) networks, as in HER baselines;
            # the actor's path through the critic uses detached critic weights, so one
            # backward pass gives each network exactly the gradient of its own loss.
            q = self.critic(x, batch["actions"])
            c_loss = critic_loss(q, y)
            demo = (batch["actions"][-n_demo:], q[-n_demo:].detach()) if n_demo else None
            a_loss, reg = self.actor_loss(x, demo)
        lap("update_forward")
        grads = torch.autograd.grad(c_loss + a_loss, self.params)
        for p, gr in zip(self.params, grads):
            p.grad = gr
        reduce_and_step(self.params, self.reduce_grads, self.opt.step, lap)
        return torch.stack((c_loss.detach(), a_loss.detach(), q.detach().mean(), reg.detach())).float()

    def actor_loss(self, x: torch.Tensor, demo: tuple[torch.Tensor, torch.Tensor] | None = None
                   ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(loss, regulariser)`` for normalised inputs ``x``; the critic's weights are constants.

        ``regulariser = action_l2 * mean(pi^2) + preact_reg * mean(z^2)``, ``z`` the
        orientation head's pre-activations (absent without an orientation head). ``demo``:
        ``(actions, Q(s, actions))`` of the last rows of ``x``, demonstrations; the loss then adds
        ``bc_weight * mean(|pi - a|^2 * [Q(s, a) > Q(s, pi)])`` (:func:`policies.ddpg_loss.bc_loss`).
        """
        L = self.loss
        pi, pre = self.actor.forward_with_preact(x)
        q_pi = self.critic(x, pi, detach_params=True)
        reg = regulariser(pi, pre, L.action_l2, L.preact_reg)
        loss = actor_loss(q_pi, reg)
        if demo is not None and L.bc_weight > 0:
            a_demo, q_demo = demo
            n = a_demo.shape[0]
            loss = loss + bc_loss(pi[-n:], a_demo, q_demo, q_pi[-n:].detach(), L.q_filter, L.bc_weight)
        return loss, reg

    def set_lr_scale(self, scale: float) -> None:
        """Both learning rates at ``scale`` times the config's (the trainer's schedule, once an
        epoch); every Adam step, fused or not, reads them from the optimiser's groups."""
        actor_group, critic_group = self.opt.param_groups
        actor_group["lr"] = self.cfg.lr_actor * scale
        critic_group["lr"] = self.cfg.lr_critic * scale

    @torch.no_grad()
    def soft_update(self, tau: float | None = None) -> None:
        """Polyak averaging of both target networks: ``t <- (1 - tau) t + tau p``."""
        tau = self.cfg.polyak_tau if tau is None else tau
        for net, tgt in ((self.actor, self.actor_target), (self.critic, self.critic_target)):
            tp = [p.data for p in tgt.parameters()]
            sp = [p.data for p in net.parameters()]
            torch._foreach_lerp_(tp, sp, tau)
        if self._fast is not None:
            self._fast.mark_targets_stale()

    def sync_normalizers(self) -> None:
        """Fold the local normaliser sums in, summed over workers."""
        self.o_norm.recompute_stats(D.all_reduce_sum)
        self.g_norm.recompute_stats(D.all_reduce_sum)

    # -- persistence ------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "opt": self.opt.state_dict(),
            "o_norm": self.o_norm.state_dict(),
            "g_norm": self.g_norm.state_dict(),
        }

    def load_state_dict(self, sd: dict, networks_only: bool = False) -> None:
        """Load a saved agent. ``networks_only`` (pre-training) loads networks and normalisers
        but keeps fresh optimisers. Shape mismatches raise one error naming every tensor."""
        problems = []
        for name in ("actor", "critic", "actor_target", "critic_target"):
            own = getattr(self, name).state_dict()
            theirs = sd[name]
            for k in sorted(set(own) | set(theirs)):
                if k not in theirs:
                    problems.append(f"{name}.{k}: missing from the checkpoint (model has {tuple(own[k].shape)})")
                elif k not in own:
                    problems.append(f"{name}.{k}: not in the model (checkpoint has {tuple(theirs[k].shape)})")
                elif tuple(own[k].shape) != tuple(theirs[k].shape):
                    problems.append(
                        f"{name}.{k}: checkpoint has shape {tuple(theirs[k].shape)}, model needs {tuple(own[k].shape)}"
                    )
        for name, norm in (("o_norm", self.o_norm), ("g_norm", self.g_norm)):
            if int(sd[name]["size"]) != norm.size:
                problems.append(f"{name}: checkpoint has size {int(sd[name]['size'])}, model needs {norm.size}")
        if problems:
            raise ValueError("incompatible checkpoint:\n  " + "\n  ".join(problems))
        for name in ("actor", "critic", "actor_target", "critic_target"):
            getattr(self, name).load_state_dict(sd[name])
        self.o_norm.load_state_dict(sd["o_norm"])
        self.g_norm.load_state_dict(sd["g_norm"])
        if not networks_only:
            self.opt.load_state_dict(sd["opt"])
        if self._fast is not None:
            self._fast.mark_targets_stale()
