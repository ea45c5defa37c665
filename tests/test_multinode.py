"""Training across machines, run for real: two torchrun agents on this machine as two nodes
(c10d rendezvous on 127.0.0.1), so the cross-node path (the collective gradient reducer, not
shared memory) trains; and a first agent whose peer never comes ends with the rendezvous error."""

from __future__ import annotations

import csv
import socket
import subprocess
import sys
import time
from pathlib import Path

import yaml

POINT = "policies.toy_env:PointGoal-v0"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _agent(node_rank: int, port: int, out: Path, join_timeout: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nnodes", "2", "--nproc-per-node", "1",
           "--node-rank", str(node_rank), "--rdzv-backend", "c10d", "--rdzv-endpoint", f"127.0.0.1:{port}",
           "--rdzv-id", f"dextgen-test-{port}", "--rdzv-conf", f"join_timeout={join_timeout}",
           "-m", "policies.worker", "--env", POINT, "--seed", "0", "--out", str(out), "--no-progress",
           "--no-tensorboard", "--threads", "1"]
    for kv in ("epochs=1", "cycles=2", "rollouts_per_worker=2", "envs_per_worker=2", "n_batches=3", "batch_size=16",
               "test_episodes=4", "buffer_size=1000", "hidden=[16, 16]", "early_stop_success=null"):
        cmd += ["--set", kv]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_agents_train_one_epoch_across_nodes(tmp_path):
    port, out = _free_port(), tmp_path / "run"
    agents = [_agent(r, port, out, 120) for r in (0, 1)]
    try:
        results = [a.communicate(timeout=170) for a in agents]
    finally:
        for a in agents:
            a.kill()
    for a, (_o, err) in zip(agents, results):
        assert a.returncode == 0, err[-3000:]
    with (out / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and int(rows[0]["env_steps"]) == 2 * 2 * 2 * 10  # both nodes' rollouts counted
    assert float(rows[0]["t_grad_average"]) > 0
    made_by = yaml.safe_load((out / "config.yaml").read_text())["made_by"]
    assert made_by[0]["workers"] == 2 and made_by[0]["grad_reduce"] == "collective"  # not shared memory


def test_a_peer_that_never_comes_ends_the_agent_with_the_rendezvous_error(tmp_path):
    port = _free_port()
    t = time.perf_counter()
    agent = _agent(0, port, tmp_path / "run", 15)
    try:
        _out, err = agent.communicate(timeout=120)
    finally:
        agent.kill()
    assert agent.returncode != 0
    assert time.perf_counter() - t < 90
    assert "RendezvousTimeoutError" in err or "timed out" in err.lower() or "timeout" in err.lower(), err[-2000:]
    assert not (tmp_path / "run" / "metrics.csv").exists()
