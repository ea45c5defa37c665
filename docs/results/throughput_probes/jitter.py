"""Per-call time distribution of one bf16 update (graph + Adam) and minor faults per call."""
import sys, time, json, resource
sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[3]))
import torch, numpy as np
torch.set_num_threads(1)
from benchmarks.update import _bench_agent, _random_batch
from policies.networks import parse_action_layout
obs, goal, act = 40, 3, 10
layout = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}
heads = parse_action_layout(layout, act, "6d")
agent = _bench_agent(obs, goal, heads, act, (256,)*4, "bf16", "cpu", 0, True)
rng = np.random.default_rng(0)
batch = _random_batch(agent, rng, 256, obs, goal, act)
agent.prepare_update(256)
for _ in range(50): agent.update(batch)
ts = []; f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(int(sys.argv[1]) if len(sys.argv) > 1 else 1000):
    t0 = time.perf_counter(); agent.update(batch); ts.append(time.perf_counter() - t0)
f1 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
ts = np.array(ts) * 1e3
print(json.dumps({"n": len(ts), "mean": round(ts.mean(), 3), "p10": round(np.percentile(ts, 10), 3), "p50": round(np.median(ts), 3),
   "p90": round(np.percentile(ts, 90), 3), "p99": round(np.percentile(ts, 99), 3), "max": round(ts.max(), 3),
   "minflt_per_call": (f1 - f0) / len(ts)}))
