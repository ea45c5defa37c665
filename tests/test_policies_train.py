"""policies.train end to end on the toy goal envs: learning, checkpoints, resume, CLIs."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from policies import cli
from policies.checkpoint import FORMAT_VERSION, load_file
from policies.evaluate import evaluate, load_policy
from policies.timing import PHASES
from policies.config import MADE_BY, TrainConfig, load_config
from policies.train import train

POINT = "policies.toy_env:PointGoal-v0"
ORIENT = "policies.toy_env:PointGoalOrient-v0"


def _tiny(**kw) -> TrainConfig:
    base = dict(env_id=POINT, epochs=2, cycles=3, rollouts_per_worker=2, envs_per_worker=2, n_batches=5,
                batch_size=32, test_episodes=4, buffer_size=2000, hidden=[16, 16], progress=False,
                tensorboard=False, threads=1, early_stop_success=None)
    base.update(kw)
    return TrainConfig.from_dict(base)


def _untimed(row: dict) -> dict:
    """A metrics row without its timings."""
    return {k: v for k, v in row.items() if k != "wall_s" and not k.startswith("t_")}


def _rows(run: Path) -> list[dict]:
    with (run / "metrics.csv").open() as f:
        return list(csv.DictReader(f))


def test_learns_point_reaching(tmp_path):
    """Smoke test of learning: the 2D point reaches >= 0.9 success in a few small epochs."""
    cfg = load_config("configs/toy_point.yaml", {"threads": 1, "progress": False, "tensorboard": False,
                                                 "epochs": 15, "test_episodes": 40})
    summary = train(cfg, tmp_path / "run")
    assert summary["success_rate"] >= 0.9, _rows(tmp_path / "run")
    res = evaluate(load_policy(tmp_path / "run"), episodes=50, seed=123)
    assert res["success_rate"] >= 0.8


def test_outputs_and_same_seed_same_result(tmp_path):
    s1 = train(_tiny(seed=3), tmp_path / "a")
    train(_tiny(seed=3), tmp_path / "b")
    r1, r2 = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    times = [f"t_{p}" for p in PHASES]
    assert list(r1[0]) == ["epoch", "env_steps", "wall_s", "success_rate", "success_high", "success_low",
                           "lift_rate", "threshold", "critic_loss", "actor_loss", "mean_q", "regulariser", *times]
    assert r1[0]["success_high"] == r1[0]["lift_rate"] == ""  # the point env declares no object height
    made_by = yaml.safe_load((tmp_path / "a" / "config.yaml").read_text())["made_by"]
    assert made_by[0]["precision"] == s1["precision"] and made_by[0]["cpu_model"]
    assert made_by[0]["precision_reason"].startswith(s1["precision"])
    assert load_config(tmp_path / "a" / "config.yaml").seed == 3  # the record is no setting
    for a, b in zip(r1, r2):
        assert _untimed(a) == _untimed(b)
    prev = 0.0
    for r in r1:  # the time split of a row covers its wall time since the previous row
        split = [float(r[t]) for t in times]
        assert min(split) >= 0 and float(r["t_update_forward"]) > 0 and float(r["t_rollout"]) > 0
        assert sum(split) == pytest.approx(float(r["wall_s"]) - prev, abs=0.01)
        prev = float(r["wall_s"])
    assert set(s1["phase_s"]) == set(PHASES) and s1["loop_env_steps"] == s1["env_steps"]
    assert sum(s1["phase_s"].values()) == pytest.approx(s1["loop_s"], rel=1e-3, abs=1e-3)
    assert s1["env_steps"] == 2 * 3 * 2 * 10
    ck = load_file(tmp_path / "a" / "checkpoint.pt", "checkpoint", weights_only=False)
    assert ck["format_version"] == FORMAT_VERSION and ck["epoch"] == 2
    assert {"agent", "threshold", "torch_rng", "config", "metrics"} <= set(ck)
    pol = torch.load(tmp_path / "a" / "policy.pt", weights_only=True)  # safe to load
    assert pol["env_id"] == POINT and pol["heads"] == [["translation", 0, 2, "tanh"]]
    assert not list(tmp_path.glob("a/.*.tmp"))  # atomic writes leave no temporaries
    with pytest.raises(ValueError, match="already holds a run"):
        train(_tiny(seed=3), tmp_path / "a")


def test_resume_continues_exactly(tmp_path):
    full = tmp_path / "full"
    part = tmp_path / "part"
    train(_tiny(seed=5), full)
    train(_tiny(seed=5), part, stop_after_epochs=1)  # "killed" after epoch 1
    assert len(_rows(part)) == 1
    train(_tiny(seed=5), part, resume=part)
    ra, rb = _rows(full), _rows(part)
    assert len(rb) == 2
    for a, b in zip(ra, rb):
        assert _untimed(a) == _untimed(b)
    assert all(float(r["t_update_forward"]) > 0 for r in rb)  # the resumed run's rows keep their time split
    pa, pb = load_policy(full), load_policy(part)
    for x, y in zip(pa.actor.parameters(), pb.actor.parameters()):
        assert torch.equal(x, y)


def test_orientation_curriculum_and_init_from(tmp_path):
    cfg = _tiny(env_id=ORIENT, epochs=3, curriculum_success=0.0, curriculum_factor=2.0, curriculum_floor=0.5)
    s = train(cfg, tmp_path / "o")
    thr = [float(r["threshold"]) for r in _rows(tmp_path / "o")]
    assert thr == pytest.approx([np.pi, np.pi / 2, np.pi / 4])
    assert s["threshold"] == pytest.approx(0.5)  # floor
    pol = load_policy(tmp_path / "o")
    assert pol.angle_threshold == pytest.approx(0.5)
    env = pol.make_env()
    assert env.unwrapped.angle_threshold == pytest.approx(0.5)
    obs, _ = env.reset(seed=0)
    a = pol.act(obs)
    assert a.shape == (8,) and abs(np.linalg.norm(a[2:5]) - 1) < 1e-5
    # pre-training from a compatible run works; an incompatible one names the tensors
    train(_tiny(env_id=ORIENT, epochs=1), tmp_path / "o2", init_from=tmp_path / "o")
    with pytest.raises(ValueError, match=r"actor\.net\.0\.weight"):
        train(_tiny(epochs=1), tmp_path / "p", init_from=tmp_path / "o")


def test_euler_repr_and_config_errors(tmp_path):
    s = train(_tiny(env_id=ORIENT, epochs=1, env_kwargs={"orientation_repr": "euler"}), tmp_path / "e")
    pol = load_policy(tmp_path / "e")
    assert [h.kind for h in pol.heads] == ["tanh", "euler"]
    assert s["epochs"] == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("epochs: 3\nlearning_rate: 0.1\n")
    with pytest.raises(ValueError, match=r"bad\.yaml.*'learning_rate'"):
        load_config(bad)
    bad.write_text("epochs: many\n")
    with pytest.raises(ValueError, match="'epochs' expected an integer, got 'many'"):
        load_config(bad)


def test_cli_train_eval_plot(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--env", POINT, "--epochs", "1", "--cycles", "2", "--batches", "3", "--batch-size", "16",
            "--test-episodes", "2", "--set", "hidden=[8]", "--set", "buffer_size=1000", "--no-progress",
            "--no-tensorboard", "--threads", "1", "--out", str(run), "--json"]
    assert cli.train_main(args) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["epochs"] == 1
    # resume with more epochs
    assert cli.train_main(["--resume", str(run), "--epochs", "2", "--no-progress", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["epochs"] == 2
    assert cli.eval_main(["--policy", str(run), "--episodes", "5", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["episodes"] == 5 and 0.0 <= res["success_rate"] <= 1.0 and "mean_return" in res
    fig = tmp_path / "fig.png"
    assert cli.plot_main([str(run), str(run), "--out", str(fig), "--csv", str(tmp_path / "c.csv")]) == 0
    assert fig.stat().st_size > 1000
    assert "n_runs" in (tmp_path / "c.csv").read_text()
    assert cli.train_main(["--env-kwargs", "[1]", "--out", str(tmp_path / "x")]) == 2
    assert cli.eval_main(["--policy", str(tmp_path / "missing")]) == 2


def test_two_workers_with_torchrun(tmp_path):
    """`dextgen train --workers 2` launches torch.distributed.run with policies.worker."""
    run = tmp_path / "w2"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.pop("WORLD_SIZE", None)
    cmd = [sys.executable, "-c", "import sys; from policies.cli import train_main; sys.exit(train_main(sys.argv[1:]))",
           "--workers", "2", "--env", POINT, "--epochs", "1", "--cycles", "2", "--batches", "2",
           "--batch-size", "16", "--test-episodes", "3", "--set", "hidden=[8]", "--set", "buffer_size=1000",
           "--no-progress", "--no-tensorboard", "--out", str(run), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120, cwd=Path(__file__).parents[1])
    assert p.returncode == 0, p.stderr[-3000:]
    summary = json.loads([l for l in p.stdout.splitlines() if l.startswith("{")][-1])
    assert summary["world_size"] == 2
    assert summary["env_steps"] == 2 * 2 * 2 * 10  # both workers' steps counted
    assert (run / "worker_0.e1.pt").exists() and (run / "worker_1.e1.pt").exists()  # named by the checkpoint
    assert load_file(run / "checkpoint.pt", "checkpoint", weights_only=False)["worker_files"] == [
        "worker_0.e1.pt", "worker_1.e1.pt"]
    assert len(_rows(run)) == 1


@pytest.mark.parametrize("path", sorted(str(p) for p in Path(__file__).parents[1].glob("configs/*.yaml")))
def test_shipped_configs_load(path):
    cfg = load_config(path)
    assert cfg.loop.epochs >= 1 and cfg.agent.target_bounds()[0] < 0


def test_paper_defaults():
    cfg = load_config(Path(__file__).parents[1] / "configs" / "ddpg_her.yaml")
    assert cfg == TrainConfig()  # the YAML mirrors the dataclass defaults
    assert (cfg.loop.cycles, cfg.loop.rollouts_per_worker, cfg.loop.n_batches, cfg.loop.batch_size) == (50, 2, 40, 256)
    a = cfg.agent
    assert (a.gamma, a.polyak_tau, a.lr_actor, a.lr_critic) == (0.98, 0.05, 1e-3, 1e-3)
    assert (a.noise_eps, a.random_eps, cfg.replay.replay_k, cfg.replay.buffer_size) == (0.2, 0.3, 4.0, 1_000_000)


@pytest.mark.parametrize("path", sorted(str(p) for p in Path(__file__).parents[1].glob("docs/results/*/config.yaml")))
def test_saved_run_configs_load_and_stay_flat(path):
    """A run's flat config.yaml loads into the nested config, and writes back the same flat keys
    (``made_by``, the run's record of what made it, is not a config field)."""
    import yaml

    flat = yaml.safe_load(Path(path).read_text())
    flat.pop(MADE_BY, None)
    cfg = load_config(path)
    assert (cfg.agent.hidden, cfg.agent.precision, cfg.loop.batch_size) == (flat["hidden"], flat["precision"],
                                                                            flat["batch_size"])
    out = cfg.to_dict()
    assert list(out) == list(TrainConfig().to_dict())  # flat, in the fields' order
    assert {k: out[k] for k in flat} == flat
    assert TrainConfig.from_dict(out) == cfg


def test_policies_never_imports_dextgen_ctrl():
    import ast

    for f in (Path(__file__).parents[1] / "policies").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                assert not any(a.name.split(".")[0] == "dextgen_ctrl" for a in node.names), f
            if isinstance(node, ast.ImportFrom):
                assert (node.module or "").split(".")[0] != "dextgen_ctrl", f


def test_train_env_kwargs_reach_the_rollout_envs_only(tmp_path):
    """``train_env_kwargs`` (an exploration aid such as ``start_grasped``) goes to the rollout
    envs over ``env_kwargs``; the test envs and the policy file keep the task's kwargs, and a
    value that is not a mapping is refused by name."""
    from policies.train import _make_envs

    cfg = _tiny(env_id=ORIENT, env_kwargs={"orientation_repr": "euler"},
                train_env_kwargs={"render_mode": "rgb_array"})
    made: list = []
    train_envs, test_envs, _ = _make_envs(cfg, made)
    try:
        assert all(e.unwrapped.render_mode == "rgb_array" for e in train_envs)
        assert all(e.unwrapped.render_mode is None for e in test_envs)
        assert all(e.unwrapped.orientation_repr == "euler" for e in train_envs + test_envs)
    finally:
        for e in made:
            e.close()
    train(_tiny(epochs=1, train_env_kwargs={"render_mode": "rgb_array"}), tmp_path / "r")
    assert load_policy(tmp_path / "r").env_kwargs == {}
    with pytest.raises(ValueError, match="field 'train_env_kwargs' expected a"):
        load_config("configs/toy_point.yaml", {"train_env_kwargs": [1]})


def test_lr_schedule_reaches_the_optimiser_and_best_policy_is_kept(tmp_path, monkeypatch):
    """``lr_schedule: cosine`` sets both Adam rates each epoch (1x at the first, ``lr_final`` at the
    last); ``policy_best.pt`` holds the epoch of the highest test success, ``policy.pt`` the last."""
    from policies import ddpg, train as train_mod

    assert ddpg.lr_scale("cosine", 0.1, 0, 5) == 1.0 and ddpg.lr_scale("cosine", 0.1, 4, 5) == pytest.approx(0.1)
    assert ddpg.lr_scale("cosine", 0.1, 2, 5) == pytest.approx(0.55) and ddpg.lr_scale("constant", 0.1, 4, 5) == 1.0
    late = [ddpg.lr_scale("cosine", 0.1, e, 5, start=0.5) for e in range(5)]  # held for half the epochs
    assert late == pytest.approx([1.0, 1.0, 1.0, 0.55, 0.1])
    seen: list[tuple[float, float]] = []
    real = ddpg.DDPGAgent.set_lr_scale

    def spy(self, scale):
        real(self, scale)
        seen.append(tuple(g["lr"] for g in self.opt.param_groups))

    monkeypatch.setattr(ddpg.DDPGAgent, "set_lr_scale", spy)
    successes = iter([0.25, 0.75, 0.5])  # the test success of epochs 1..3
    real_row = train_mod.metrics_row

    def row(*a, **k):
        r = real_row(*a, **k)
        r["success_rate"] = next(successes)
        return r

    monkeypatch.setattr(train_mod, "metrics_row", row)
    train(_tiny(epochs=3, lr_schedule="cosine", lr_final=0.2, lr_actor=1e-3, lr_critic=2e-3), tmp_path / "r")
    assert seen == [pytest.approx((1e-3, 2e-3)), pytest.approx((6e-4, 1.2e-3)), pytest.approx((2e-4, 4e-4))]
    best = torch.load(tmp_path / "r" / "policy_best.pt", weights_only=True)
    last = torch.load(tmp_path / "r" / "policy.pt", weights_only=True)
    assert (best["epoch"], best["success_rate"]) == (2, 0.75) and last["epoch"] == 3
    assert any(not torch.equal(best["actor"][k], last["actor"][k]) for k in best["actor"])
    with pytest.raises(ValueError, match="lr_schedule"):
        train(_tiny(lr_schedule="step"), tmp_path / "bad")
    with pytest.raises(ValueError, match="lr_final"):
        train(_tiny(lr_final=0.0), tmp_path / "bad")
    with pytest.raises(ValueError, match="lr_decay_start"):
        train(_tiny(lr_decay_start=1.0), tmp_path / "bad")


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_lr_scale_reaches_every_precisions_adam_step(precision):
    """``set_lr_scale`` changes the step the update takes, on the fp32 and the bf16 path alike:
    from the same weights and batch, a scale of 0.1 moves every network a tenth as far."""
    from policies.ddpg import AgentConfig, DDPGAgent
    from policies.networks import HeadSpec

    rng = np.random.default_rng(0)
    n = 64
    batch = {"obs": rng.normal(size=(n, 4)), "obs_next": rng.normal(size=(n, 4)), "g": rng.normal(size=(n, 3)),
             "actions": rng.uniform(-1, 1, size=(n, 2)), "rewards": -rng.integers(0, 2, size=n)}
    batch = {k: v.astype(np.float32) for k, v in batch.items()}
    moved = {}
    for scale in (1.0, 0.1):
        torch.manual_seed(0)
        a = DDPGAgent(4, 3, [HeadSpec("translation", 0, 2, "tanh")], -np.ones(2), np.ones(2),
                      AgentConfig(hidden=[16], precision=precision, compile=False), device="cpu")
        before = [p.detach().clone() for p in a.params]
        a.set_lr_scale(scale)
        a.update(a.batch_to_torch(batch))  # (Adam's first step moves each weight by about lr)
        moved[scale] = torch.stack([(p.detach() - b).abs().max() for p, b in zip(a.params, before)])
    assert torch.all(moved[1.0] > 0)
    torch.testing.assert_close(moved[0.1], 0.1 * moved[1.0], rtol=0.05, atol=1e-7)
