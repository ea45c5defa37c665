"""benchmarks.update, .allreduce, .checkpoint, .train: the trainer's benchmarks run, and the update's matmul floor counts its products."""

import json

import numpy as np
import pytest
import torch

from benchmarks.update import bench_update, matmul_shapes
from dextgen import cli
from policies.ddpg import AgentConfig, DDPGAgent
from policies.networks import parse_action_layout


def test_floor_has_the_updates_matrix_products():
    layout = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}
    agent = DDPGAgent(7, 3, parse_action_layout(layout, 10), -np.ones(10), np.ones(10),
                      AgentConfig(hidden=[16, 16], precision="fp32"))  # the floor counts the fp32 update's products
    rng = np.random.default_rng(0)
    batch = agent.batch_to_torch({
        "obs": rng.normal(size=(8, 7)).astype(np.float32), "obs_next": rng.normal(size=(8, 7)).astype(np.float32),
        "g": rng.normal(size=(8, 3)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (8, 10)).astype(np.float32), "rewards": -np.ones(8, np.float32)})
    agent.update(batch)
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        agent.update(batch)
    n = sum(e.count for e in prof.key_averages() if e.key in ("aten::mm", "aten::addmm"))
    assert n == len(matmul_shapes(7, 3, 10, [16, 16], 8))


def test_bench_update_json(capsys):
    res = bench_update(hidden=[32, 32], batch=32, iters=3, warmup=1)
    assert {"update_ms", "matmul_floor_ms", "ratio"} <= set(res) and res["ratio"] > 0
    assert cli.main(["bench", "update", "--hidden", "16", "--batch-size", "16", "--iters", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["threads"] == 1 and out["update_ms"] > 0
    assert out["fp32_update_ms"] > 0 and out["fast_update_ms"] > 0 and out["adam_ms"] > 0 and out["adam_fast_ms"] > 0
    assert out["fast_precision"] in ("fp32", "bf16")
    assert out["fast_vs_fp32"] == pytest.approx(out["fast_update_ms"] / out["fp32_update_ms"], rel=0.01)


def test_allreduce_bench_counts_the_agents_gradients():
    from benchmarks.allreduce import gradient_numel

    layout = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}
    for hidden in ([256] * 4, [16, 32]):
        agent = DDPGAgent(40, 3, parse_action_layout(layout, 10), -np.ones(10), np.ones(10),
                          AgentConfig(hidden=hidden))
        n = sum(p.numel() for p in agent.params)
        assert gradient_numel(40, 3, 10, hidden) == n


def test_bench_train_json(capsys):
    """A very short real run at each precision: fields, shares adding up to 1, no NaN."""
    from policies.timing import PHASES

    argv = ["--env", "policies.toy_env:PointGoal-v0", "--config", "configs/toy_point.yaml", "--seconds", "1",
            "--set", "threads=1", "--set", "test_episodes=4", "--set", "cycles=3", "--json"]
    assert cli.main(["bench", "train", *argv]) == 0

    def no_nan(name):
        raise AssertionError(f"{name} in the JSON")

    out = json.loads(capsys.readouterr().out, parse_constant=no_nan)
    for run in (out, out["fp32"]):
        assert run["env_steps_per_s"] > 0 and run["env_steps"] > 0 and run["loop_s"] > 0
        assert set(run["shares"]) == set(PHASES) == set(run["phase_s"])
        assert sum(run["shares"].values()) == pytest.approx(1.0, abs=0.005)
        assert run["shares"]["update_forward"] > 0 and run["shares"]["rollout"] > 0 and run["shares"]["test"] > 0
        assert sum(run["phase_s"].values()) == pytest.approx(run["loop_s"], rel=0.01)
    assert out["fp32"]["precision"] == "fp32" and out["precision"] in ("fp32", "bf16")
    assert out["speedup"] == pytest.approx(out["env_steps_per_s"] / out["fp32"]["env_steps_per_s"], rel=0.01)
    assert cli.main(["bench", "train", *argv[:-1], "--precision", "fp32", "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert one["precision"] == "fp32" and "fp32" not in one and "speedup" not in one


def test_bench_checkpoint_saves_an_epoch_not_the_buffer_and_rebuilds_it(tmp_path, capsys):
    """A full buffer of 200 episodes, 30 new ones an epoch: a worker file holds the 30 (under
    a fifth of the whole buffer's bytes), and a resume loads ceil(200 / 30) = 7 files back
    into the same buffer."""
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text("env_id: policies.toy_env:PointGoal-v0\ncycles: 1\nrollouts_per_worker: 30\nbuffer_size: 2000\n")
    assert cli.main(["bench", "checkpoint", "--config", str(cfg), "--repeats", "1", "--dir", str(tmp_path),
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["T"], out["buffer_episodes"], out["epoch_episodes"]) == (10, 200, 30)
    assert out["restored_exactly"] and out["chain_files"] == 7
    assert out["delta_bytes"] < out["whole_bytes"] / 5
    assert not list(tmp_path.glob("dextgen-bench-ckpt-*"))  # its files are gone
