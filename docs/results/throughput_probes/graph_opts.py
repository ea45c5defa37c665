"""Time the compiled bf16 step under different inductor options (batch 256, 4x256, 1 thread)."""
import sys, time, json
sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[3]))
import torch, numpy as np
torch.set_num_threads(1)
from benchmarks.update import _bench_agent, _random_batch
from policies.networks import parse_action_layout
import policies.update_graph as ug
import torch._inductor.config as ic

variant = sys.argv[1]
OPTS = {
 "base": {"compile_threads": 1, "cpp_wrapper": True, "cpp.threads": 1},
 "autotune": {"compile_threads": 1, "cpp_wrapper": True, "cpp.threads": 1, "max_autotune": True,
              "max_autotune_gemm_backends": "CPP,ATEN"},
 "autotune_cpp": {"compile_threads": 1, "cpp_wrapper": True, "cpp.threads": 1, "max_autotune": True,
              "max_autotune_gemm_backends": "CPP"},
}[variant]
obs, goal = 40, 3
layout = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}
act = 10
heads = parse_action_layout(layout, act, "6d")
agent = _bench_agent(obs, goal, heads, act, (256,)*4, "bf16", "cpu", 0, False)
rng = np.random.default_rng(0)
batch = _random_batch(agent, rng, 256, obs, goal, act)
up = agent._fast if hasattr(agent, "_fast") else None
print([k for k in vars(agent) if 'upd' in k.lower() or 'fast' in k.lower() or 'bf16' in k.lower()])
f = agent._fast
ag = agent
o = ag.actor._orient
spec = ug.StepSpec(ag.obs_dim, ag.goal_dim, f._rot6d, (o.start, o.stop) if o is not None else None, ag.loss)
f._refresh()
args = f._graph_args(batch)
fn = torch.compile(ug.make_step(spec), fullgraph=True, dynamic=False)
t0 = time.perf_counter()
with torch.no_grad(), ic.patch(OPTS):
    ref = fn(*args)
tc = time.perf_counter() - t0
eager = ug.make_step(spec)
with torch.no_grad():
    ref_e = eager(*args)
err = (ref[0] - ref_e[0]).abs().max().item() / ref_e[0].abs().max().item()
ts = []
with torch.no_grad():
    for _ in range(30): fn(*args)
    for r in range(7):
        t0 = time.perf_counter()
        for _ in range(50): fn(*args)
        ts.append((time.perf_counter() - t0) / 50 * 1e3)
print(json.dumps({"variant": variant, "compile_s": round(tc, 1), "ms_median": round(sorted(ts)[3], 3), "ms_min": round(min(ts), 3), "rel_err_vs_eager": err}))
