import sys, time
sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[3]))
import numpy as np, torch
torch.set_num_threads(1)
from policies.rollout import make_env, inspect_env
from policies.ddpg import DDPGAgent, AgentConfig
env = make_env("DextGen/ParallelJawCube-v2")
spec = inspect_env(env)
agent = DDPGAgent(spec.obs_dim, spec.goal_dim, spec.heads, spec.action_low, spec.action_high, AgentConfig(), spec.obs_raw, spec.goal_raw, torch.device("cpu"))
o, _ = env.reset(seed=0)
obs = np.stack([o["observation"]]*2).astype(np.float32); g = np.stack([o["desired_goal"]]*2).astype(np.float32)
rng = np.random.default_rng(0)
def tm(f, n=2000):
    for _ in range(100): f()
    t0 = time.perf_counter()
    for _ in range(n): f()
    return (time.perf_counter() - t0) / n * 1e6
print("act greedy us", tm(lambda: agent.act(obs, g)))
print("act explore us", tm(lambda: agent.act(obs, g, explore=True, rng=rng)))
h = agent._host
import numpy as np
x = np.random.rand(2, 256).astype(np.float32); W = np.random.rand(256, 256).astype(np.float32)
print("matmul 2x256 @ W.T us", tm(lambda: x @ W.T, 20000))
print("detach numpy us", tm(lambda: h._linears[1].weight.detach().numpy(), 20000))
print("normalize us", tm(lambda: h.o_norm.normalize(obs), 20000))
a = env.action_space.sample()
def st():
    env.step(a)
print("env step us", tm(st, 1000))
