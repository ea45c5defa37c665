"""Update times by position in a 40-update block, with 100 env steps (2 envs x 50) between blocks, as in a cycle."""
import sys, time, json
sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[3]))
import numpy as np, torch
torch.set_num_threads(1)
from policies.rollout import make_env, inspect_env
from policies.ddpg import DDPGAgent, AgentConfig
from policies.her import HERReplayBuffer, future_p_from_k
envs = [make_env("DextGen/ParallelJawCube-v2") for _ in range(2)]
spec = inspect_env(envs[0])
agent = DDPGAgent(spec.obs_dim, spec.goal_dim, spec.heads, spec.action_low, spec.action_high, AgentConfig(), spec.obs_raw, spec.goal_raw, torch.device("cpu"))
agent.prepare_update(256)
from policies.rollout import rollout
buf = HERReplayBuffer(spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T, 1_000_000, future_p_from_k(4), np.random.default_rng(0))
rng = np.random.default_rng(1)
rf = envs[0].unwrapped.compute_reward
mode = sys.argv[1]
pos = np.zeros(40); cnt = 0; samp = []
for cyc in range(60):
    if mode == "env" or cyc < 3:
        ep = rollout(envs, agent, spec.T, True, rng)
        buf.store_episodes(ep["obs"], ep["ag"], ep["g"], ep["actions"], ep["lengths"])
    for i in range(40):
        t0 = time.perf_counter()
        b = agent.batch_to_torch(buf.sample(256, rf))
        t1 = time.perf_counter()
        agent.update(b)
        t2 = time.perf_counter()
        if cyc >= 5: pos[i] += (t2 - t1) * 1e3; samp.append((t1 - t0) * 1e3)
    if cyc >= 5: cnt += 1
pos /= cnt
print(json.dumps({"mode": mode, "first5": np.round(pos[:5], 2).tolist(), "mean_rest": round(pos[5:].mean(), 3), "mean": round(pos.mean(), 3), "sample_ms": round(np.mean(samp), 3)}))
