"""policies.fast_update: the bf16 update against fp32 autograd, the Adam call, precision choice."""

import copy

import numpy as np
import pytest
import torch

from policies import distributed as D
from policies.ddpg import AgentConfig, DDPGAgent
from policies.fast_update import FusedAdamStep, cpu_has_fast_bf16, resolve_precision
from policies.networks import parse_action_layout
from policies import update_graph
from policies.update_graph import can_compile

LAYOUTS = {
    "6d": ({"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}, 10, "6d"),
    "euler": ({"translation": slice(0, 3), "orientation": slice(3, 6)}, 6, "euler"),
    "plain": (None, 4, None),
}


def _agent(precision, layout="6d", obs=11, goal=3, hidden=(96, 96, 96), seed=0, **cfg):
    lay, act, repr_ = LAYOUTS[layout]
    torch.manual_seed(seed)
    agent = DDPGAgent(obs, goal, parse_action_layout(lay, act, repr_), -np.ones(act), np.ones(act),
                      AgentConfig(hidden=list(hidden), precision=precision, **cfg))
    rng = np.random.default_rng(seed)
    agent.o_norm.update(rng.standard_normal((500, obs)) * 2 + 1)
    agent.g_norm.update(rng.standard_normal((500, goal)))
    agent.sync_normalizers()
    with torch.no_grad():  # targets that differ from the networks
        for p in list(agent.actor_target.parameters()) + list(agent.critic_target.parameters()):
            p.mul_(0.9)
    if agent._fast is not None:
        agent._fast.mark_targets_stale()
    return agent


def _batch(agent, B, seed=1):
    rng = np.random.default_rng(seed)
    a = agent.actor.project(torch.as_tensor(rng.uniform(-1, 1, (B, agent.act_dim)).astype(np.float32))).numpy()
    return agent.batch_to_torch({
        "obs": (rng.standard_normal((B, agent.obs_dim)) * 2 + 1).astype(np.float32),
        "obs_next": (rng.standard_normal((B, agent.obs_dim)) * 2 + 1).astype(np.float32),
        "g": rng.standard_normal((B, agent.goal_dim)).astype(np.float32),
        "actions": a, "rewards": -(rng.random(B) < 0.6).astype(np.float32)})


def _rel(a, b):
    return float((a - b).norm() / b.norm().clamp_min(1e-12))


def test_precision_choice():
    assert resolve_precision("fp32", "cpu") == "fp32" and resolve_precision("bf16", "cpu") == "bf16"
    assert resolve_precision("auto", "cpu") == ("bf16" if cpu_has_fast_bf16() else "fp32")
    with pytest.raises(ValueError, match="precision"):
        resolve_precision("fp16", "cpu")
    assert _agent("fp32")._fast is None and _agent("bf16")._fast is not None
    assert _agent("auto").precision == resolve_precision("auto", "cpu")


@pytest.mark.parametrize("compile", [False, True], ids=["hand-written", "compiled"])
@pytest.mark.parametrize("layout,action_l2,B", [("6d", 0.0, 128), ("6d", 0.5, 37), ("euler", 0.2, 64),
                                                ("plain", 0.0, 50)])
def test_bf16_gradients_match_fp32_autograd(layout, action_l2, B, compile):
    """One update's gradients (before averaging and Adam) and statistics, bf16 against fp32."""
    ref = _agent("fp32", layout, action_l2=action_l2)
    fast = _agent("bf16", layout, action_l2=action_l2, compile=compile)
    batch = _batch(ref, B)
    s_ref, s_fast = ref.update(batch), fast.update(batch)
    assert torch.isfinite(s_fast).all()
    assert torch.allclose(s_fast, s_ref, rtol=3e-2, atol=3e-3), (s_fast, s_ref)
    g_ref = [p.grad for p in ref.params]
    g_fast = [p.grad for p in fast.params]
    for i, (gf, gr) in enumerate(zip(g_fast, g_ref)):
        assert gf.dtype == torch.float32 and gf.shape == gr.shape
        assert _rel(gf, gr) < 0.15, (i, tuple(gr.shape), _rel(gf, gr))  # bf16: 8-bit mantissas
    flat_f, flat_r = torch.cat([g.reshape(-1) for g in g_fast]), torch.cat([g.reshape(-1) for g in g_ref])
    assert _rel(flat_f, flat_r) < 0.03
    # as close as autograd under bf16 autocast gets (same products in bf16, casts per product)
    auto = _agent("fp32", layout, action_l2=action_l2)
    auto.precision = "bf16"  # the autograd update under autocast
    auto.update(batch)
    flat_a = torch.cat([p.grad.reshape(-1) for p in auto.params])
    assert _rel(flat_f, flat_r) < 1.5 * _rel(flat_a, flat_r) + 1e-3


@pytest.mark.parametrize("compile", [False, True], ids=["hand-written", "compiled"])
def test_bf16_update_with_demonstrations_matches_fp32(compile):
    """A batch ending in demonstration rows adds the behaviour-cloning term on the bf16 update
    as on the fp32 one; the compiled agent runs such a batch on its hand-written passes, even at
    the compiled batch size. (Without the Q-filter here: its comparisons flip on near-ties in
    bf16; the filter itself is the next test's.)"""
    B, n_demo = 128, 32
    ref = _agent("fp32", bc_weight=2.0, q_filter=False)
    fast = _agent("bf16", bc_weight=2.0, q_filter=False, compile=compile)
    plain = _agent("bf16", bc_weight=2.0, q_filter=False, compile=False)
    batch = _batch(ref, B)
    if compile:
        fast.prepare_update(B)
    s_plain = plain.update(dict(batch))
    batch["n_demo"] = n_demo
    s_ref, s_fast = ref.update(batch), fast.update(batch)
    assert torch.allclose(s_fast, s_ref, rtol=3e-2, atol=3e-3), (s_fast, s_ref)
    assert s_fast[1] > s_plain[1] + 0.05  # the actor loss carries the BC term (not the plain step's)
    flat_f = torch.cat([p.grad.reshape(-1) for p in fast.params])
    flat_r = torch.cat([p.grad.reshape(-1) for p in ref.params])
    auto = _agent("fp32", bc_weight=2.0, q_filter=False)
    auto.precision = "bf16"  # autograd under bf16 autocast, the same batch: the closeness bf16 allows
    auto.update(batch)
    flat_a = torch.cat([p.grad.reshape(-1) for p in auto.params])
    assert _rel(flat_f, flat_r) < 1.5 * _rel(flat_a, flat_r) + 1e-3, (_rel(flat_f, flat_r), _rel(flat_a, flat_r))
    n_actor = sum(p.numel() for p in ref.actor.parameters())
    flat_p = torch.cat([p.grad.reshape(-1) for p in plain.params])
    assert _rel(flat_p[:n_actor], flat_r[:n_actor]) > 0.1  # (so the match above is the BC term's)


@pytest.mark.parametrize("q_filter", [True, False])
def test_bf16_bc_term_is_the_fp32_bc_loss_and_its_gradient(q_filter):
    """The bf16 update's BC term and its gradient in pi are :func:`policies.ddpg.bc_loss` and
    its autograd gradient, the Q-filter dropping the rows where the critic prefers the actor."""
    from policies.ddpg import bc_loss

    fast = _agent("bf16", bc_weight=1.5, q_filter=q_filter, compile=False)
    rng = np.random.default_rng(4)
    pi = torch.tensor(rng.uniform(-1, 1, (24, 10)), dtype=torch.float32, requires_grad=True)
    a = torch.tensor(rng.uniform(-1, 1, (24, 10)), dtype=torch.float32)
    q_demo, q_pi = torch.tensor(rng.normal(size=24), dtype=torch.float32), torch.tensor(rng.normal(size=24), dtype=torch.float32)
    loss, grad = fast._fast._bc(pi.detach(), a, q_demo, q_pi)
    ref = 1.5 * bc_loss(pi, a, q_demo, q_pi, q_filter)
    (ref_grad,) = torch.autograd.grad(ref, pi)
    assert torch.allclose(loss, ref.detach(), rtol=1e-6) and torch.allclose(grad, ref_grad, atol=1e-7)
    dropped = q_demo <= q_pi
    assert bool(dropped.any()) and bool((~dropped).any())
    assert (grad[dropped].abs().max() == 0) == q_filter


def test_fp32_update_is_the_autograd_step():
    """precision fp32 is the autograd update, bit for bit (written out here)."""
    agent = _agent("fp32")
    twin = copy.deepcopy(agent)
    batch = _batch(agent, 64)
    for _ in range(3):
        stats = agent.update(batch)
        t = twin
        g = t.g_norm.normalize_torch(batch["g"])
        x = torch.cat((t.o_norm.normalize_torch(batch["obs"]), g), dim=-1)
        x2 = torch.cat((t.o_norm.normalize_torch(batch["obs_next"]), g), dim=-1)
        with torch.no_grad():
            y = (batch["rewards"] + t.cfg.gamma * t.critic_target(x2, t.actor_target(x2))).clamp_(t.target_low, t.target_high)
        q = t.critic(x, batch["actions"])
        critic_loss = (q - y).square().mean()
        actor_loss, reg = t.actor_loss(x)
        for p, gr in zip(t.params, torch.autograd.grad(critic_loss + actor_loss, t.params)):
            p.grad = gr
        t.opt.step()
        assert torch.equal(stats, torch.stack((critic_loss, actor_loss, q.mean(), reg)).detach())
        for p, r in zip(agent.params, t.params):
            assert torch.equal(p, r)


@pytest.fixture
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.mark.parametrize("compile", [False, True], ids=["hand-written", "compiled"])
def test_bf16_training_follows_fp32(compile, one_thread):
    """A few hundred updates on a small fixed data set: the losses move as fp32's do. On one
    thread, as each training worker runs: the bf16 sums' order, and so their rounding, changes
    with the thread count (the regulariser's correlation fell to 0.84 on two threads)."""
    ref, fast = _agent("fp32", hidden=(64, 64)), _agent("bf16", hidden=(64, 64), compile=compile)
    data = _batch(ref, 512, seed=5)
    rng = np.random.default_rng(0)
    hist = {"fp32": [], "bf16": []}
    for step in range(300):
        idx = torch.as_tensor(rng.integers(0, 512, 64))
        batch = {k: v[idx] for k, v in data.items()}
        for name, agent in (("fp32", ref), ("bf16", fast)):
            hist[name].append(agent.update(batch).numpy())
            if step % 10 == 9:
                agent.soft_update()
    h32, h16 = np.array(hist["fp32"]), np.array(hist["bf16"])
    assert np.isfinite(h16).all()
    for h in (h32, h16):  # the critic fits, and Q moves far from its start
        assert h[-50:, 0].mean() < 0.5 * h[:10, 0].mean()
        assert abs(h[-50:, 2].mean() - h[:10, 2].mean()) > 0.5
    for col, tol in ((0, 0.05), (1, 0.05), (2, 0.05), (3, 0.25)):  # critic, actor loss, mean Q, regulariser
        a, b = h32[-50:, col].mean(), h16[-50:, col].mean()
        assert abs(a - b) <= tol * abs(a) + 1e-3, (col, a, b)
        assert np.corrcoef(h32[:, col], h16[:, col])[0, 1] > (0.99 if col < 3 else 0.9), col


@pytest.mark.parametrize("compile", [False, True], ids=["hand-written", "compiled"])
def test_targets_follow_polyak_and_load(compile):
    """The bf16 copies of the targets are refreshed after soft_update and load_state_dict."""
    agent, ref = _agent("bf16", compile=compile), _agent("fp32")
    batch = _batch(agent, 32)
    agent.update(batch)
    ref.load_state_dict(agent.state_dict())
    for a in (agent, ref):
        a.soft_update(tau=0.5)
    s1, s2 = agent.update(batch), ref.update(batch)
    assert torch.allclose(s1, s2, rtol=3e-2, atol=3e-3)
    fresh = _agent("bf16", seed=7, compile=compile)
    fresh.load_state_dict(ref.state_dict())
    assert torch.allclose(fresh.update(batch), ref.update(batch), rtol=3e-2, atol=3e-3)


needs_compiler = pytest.mark.skipif(not can_compile(), reason="no C++ compiler for torch.compile")


@needs_compiler
@pytest.mark.parametrize("layout,action_l2", [("6d", 0.0), ("euler", 0.2), ("plain", 0.3)])
def test_compiled_step_is_the_hand_written_step(layout, action_l2):
    """The compiled graph gives the hand-written passes' statistics and gradients (to bf16
    rounding: the two sum in different orders) and updates the same parameters; a batch of
    another size runs the hand-written passes."""
    hand = _agent("bf16", layout, action_l2=action_l2, compile=False)
    comp = _agent("bf16", layout, action_l2=action_l2, compile=True)
    comp.prepare_update(64)
    assert comp.update_compiled and not hand.update_compiled
    for step in range(3):
        batch = _batch(hand, 64, seed=step)
        s_hand, s_comp = hand.update(batch), comp.update(batch)
        assert torch.allclose(s_comp, s_hand, rtol=1e-2, atol=1e-3), (step, s_comp, s_hand)
        g_hand = torch.cat([p.grad.reshape(-1) for p in hand.params])
        g_comp = torch.cat([p.grad.reshape(-1) for p in comp.params])
        assert _rel(g_comp, g_hand) < 1e-2, (step, _rel(g_comp, g_hand))
    for p, q in zip(hand.params, comp.params):
        assert _rel(q.detach(), p.detach()) < 1e-2
    other = _batch(hand, 40, seed=9)  # not the compiled size: the hand-written passes, same numbers
    s_hand, s_comp = hand.update(other), comp.update(other)
    assert comp.update_compiled and torch.allclose(s_comp, s_hand, rtol=1e-2, atol=1e-3)


@needs_compiler
def test_compiled_step_is_built_once():
    """prepare_update builds the graph; updates, soft updates and a reload then run it without
    tracing or compiling again (a second compile, e.g. for another grad mode, would cost the
    run its compile time again inside the timed loop)."""
    from torch._dynamo.utils import counters

    agent = _agent("bf16", compile=True)
    agent.prepare_update(48)
    frames = counters["stats"]["unique_graphs"]
    for step in range(4):
        agent.update(_batch(agent, 48, seed=step))
        agent.soft_update()
    agent.load_state_dict(_agent("bf16", seed=3, compile=False).state_dict())
    agent.update(_batch(agent, 48))
    assert agent.update_compiled and counters["stats"]["unique_graphs"] == frames


def test_compile_falls_back_to_the_hand_written_step(monkeypatch):
    """Without a C++ compiler the agent warns once and runs the hand-written passes."""
    monkeypatch.setattr(update_graph.shutil, "which", lambda name: None)
    agent, hand = _agent("bf16", compile=True), _agent("bf16", compile=False)
    batch = _batch(agent, 32)
    with pytest.warns(UserWarning, match="no C\\+\\+ compiler"):
        s = agent.update(batch)
    assert not agent.update_compiled
    assert torch.equal(s, hand.update(batch))  # the same hand-written step, bit for bit
    for p, q in zip(agent.params, hand.params):
        assert torch.equal(p, q)


def test_fused_adam_step_is_adams_step():
    """FusedAdamStep gives Adam(fused=True).step()'s parameters bit for bit, across a state
    reload, and leaves a state_dict that loads into a plain Adam."""
    torch.manual_seed(0)
    nets = [torch.nn.Linear(7, 5), torch.nn.Linear(5, 3)]
    twins = copy.deepcopy(nets)

    def adam(ns):
        return torch.optim.Adam([{"params": list(ns[0].parameters()), "lr": 1e-2},
                                 {"params": list(ns[1].parameters()), "lr": 3e-3}], fused=True)

    o1, o2 = adam(nets), adam(twins)
    fast = FusedAdamStep(o2)
    for step in range(12):
        for ns in (nets, twins):
            for n in ns:
                for p in n.parameters():
                    p.grad = torch.sin(p.detach() * (step + 1))
        o1.step()
        (o2.step if step == 9 else fast.step)()  # a regular step in between still counts once
        if step == 5:
            o2.load_state_dict(copy.deepcopy(o2.state_dict()))  # e.g. a resumed run
        for a, b in zip(nets, twins):
            for p, q in zip(a.parameters(), b.parameters()):
                assert torch.equal(p, q), step
    o3 = adam(copy.deepcopy(twins))
    o3.load_state_dict(o2.state_dict())
    assert all(float(s["step"]) == 12 for s in o3.state.values())


@pytest.mark.parametrize("precision", ["bf16", "fp32"])
def test_update_averages_once_with_the_agents_reducer(precision):
    """Each update hands both networks' gradients to one call of the agent's gradient reducer."""
    calls = []
    agent = _agent(precision)
    assert agent.reduce_grads is D.all_reduce_grads  # the default: the process group's all_reduce
    agent.reduce_grads = lambda params: calls.append(list(params))
    agent.update(_batch(agent, 16))
    assert len(calls) == 1 and calls[0] == agent.params
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in agent.params)


def test_subnormals_flushed_only_inside_the_update():
    agent = _agent("bf16")
    agent.update(_batch(agent, 16))
    assert float(torch.tensor([1e-40]) * 1.0) > 0  # the caller's arithmetic keeps subnormals


def test_phase_timer_splits_and_samples():
    import time

    from policies.timing import PHASES, UPDATE_PHASES, PhaseTimer

    timer = PhaseTimer()
    with timer("rollout"):
        time.sleep(0.02)
    for _ in range(3):
        timer.mark()
        for p in UPDATE_PHASES:
            time.sleep(0.002)
            timer.lap(p)
    time.sleep(0.01)
    sec = timer.take()
    assert list(sec) == list(PHASES)
    assert sec["rollout"] >= 0.02 and all(sec[p] >= 0.006 for p in UPDATE_PHASES) and sec["other"] >= 0.01
    assert timer.take()["rollout"] == 0.0  # a take starts the next interval
    syncs = []
    timer = PhaseTimer(sync=lambda: syncs.append(1), sample_every=4)
    timer.take()
    for _ in range(8):  # 2 of 8 split (with syncs), 6 timed whole and shared out
        timer.mark()
        for p, dt in zip(UPDATE_PHASES, (0.02, 0.004, 0.0, 0.0)):  # (a loaded machine oversleeps by ms)
            time.sleep(dt)
            timer.lap(p)
    sec = timer.take()
    assert len(syncs) == 2 * (1 + len(UPDATE_PHASES))
    upd = sum(sec[p] for p in UPDATE_PHASES)
    assert upd >= 8 * 0.024 and sec["update_forward"] > 2 * sec["update_backward"]
