"""policies.experiment: experiment files, the plan of runs, resuming, the curves and figure."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from policies.experiment import (EXPERIMENTS_DIR, _band, check, drawn_seeds, load_experiment, main, milestones, plan,
                                run_experiment, torchrun_command, write_outputs)

PAPER = ("orientation", "pretraining", "eigengrasps", "shadow_mesh")
# claim 2 on the parallel jaw: the fallback where the BarrettHand has not learned the sphere
FALLBACKS = ("pretraining_parallel_jaw",)
#: experiments beyond the paper's claims
BEYOND = ("exploration", "orientation_heads")
#: claims 2 and 3 again, every arm with the exploration aid that made the hands lift
WITH_AIDS = ("pretraining_grasp", "eigengrasps_grasp")
FULL = os.environ.get("DEXTGEN_FULL_TESTS", "") not in ("", "0")


def test_the_paper_experiments_load_and_plan(tmp_path: Path) -> None:
    assert sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.yaml")) == sorted((*PAPER, *FALLBACKS, *BEYOND, *WITH_AIDS))
    for name in PAPER + FALLBACKS + WITH_AIDS:
        exp = load_experiment(name)
        assert set(exp.scales) == {"reduced", "full"}
        full = exp.scales["full"]
        assert full.workers == 16 and full.seeds == (1, 50, 100, 150, 200)
        for scale in ("reduced", "full"):
            runs = plan(exp, scale, tmp_path)
            assert len(runs) == len(exp.arms) * len(exp.scales[scale].seeds)
            for r in runs:
                # an epoch of the paper's global numbers is 80k env steps on either scale
                budget = exp.scales[scale].budgets.get(r.arm.name, exp.scales[scale].budget)
                assert r.epochs == -(-budget // 80_000), (name, scale, r.arm.name)
                if r.arm.init_from:
                    assert r.init_from == tmp_path / name / scale / f"{r.arm.init_from}_s{r.seed}"
    exp = load_experiment("orientation")
    assert exp.threshold and {a.env_kwargs["orientation_repr"] for a in exp.arms} == {"6d", "euler"}
    # beyond the paper: the exploration aids, reduced scale only, every arm on the same config
    exp = load_experiment("exploration")
    runs = plan(exp, "reduced", tmp_path)
    assert {r.arm.env_id for r in runs} == {"DextGen/BarrettSphere-v2"} and len(runs) == len(exp.arms)
    assert {r.overrides["batch_size"] for r in runs} == {512}
    assert {r.arm.name: r.epochs for r in runs}["grasped_start_demos_bc"] == 30
    assert all(r.epochs == 10 for r in runs if r.arm.name != "grasped_start_demos_bc")
    demo = exp.arm("demos_bc").set["demos"]
    assert Path(demo).is_file() or (EXPERIMENTS_DIR.parent / demo).is_file()
    # claims 2 and 3 with the aid: every arm starts half of its training episodes grasped and
    # clones demonstrations of its own env (the file's env id and, for eigengrasps, its action size)
    for name in WITH_AIDS:
        for arm in load_experiment(name).arms:
            assert arm.set["train_env_kwargs"] == {"start_grasped": 0.5}, (name, arm.name)
            with np.load(EXPERIMENTS_DIR.parent / arm.set["demos"]) as d:
                assert str(d["env_id"]) == arm.env_id, (name, arm.name)
                n_hand = arm.env_kwargs.get("n_eigengrasps")
                if n_hand:  # translation, the 6D orientation, the eigengrasp weights
                    assert d["actions"].shape[-1] == 3 + 6 + n_hand, (name, arm.name)


def test_torchrun_command_for_several_machines(tmp_path: Path) -> None:
    exp = load_experiment("pretraining")
    cmd = torchrun_command(exp, "full", "pretrained", 50, tmp_path)
    assert cmd.startswith("torchrun --nnodes 2 --nproc-per-node 8 --rdzv-backend c10d")
    assert "-m policies.worker" in cmd and "--seed 50" in cmd and "--init-from" in cmd
    assert "rollouts_per_worker=2" in cmd and "batch_size=256" in cmd and "--epochs 300" in cmd


def _write(tmp_path: Path, spec: dict) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _toy(budget: int = 400) -> dict:
    arm = {"config": "configs/toy_point.yaml", "env_id": "policies.toy_env:PointGoal-v0",
           "set": {"threads": 1, "cycles": 2, "n_batches": 2, "test_episodes": 4, "episode_length": 10}}
    return {"name": "toy", "arms": [{"name": "a", **arm}, {"name": "b", **arm, "init_from": "a"}],
            "scales": {"reduced": {"workers": 1, "seeds": [0, 1], "budget": budget}}}


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("name"), "field 'name' missing"),
    (lambda d: d["arms"][1].update(init_from="b"), "must name an earlier arm"),
    (lambda d: d["arms"][1].update(name="a"), "names must differ"),
    (lambda d: d["scales"]["reduced"].update(budget=0), "budget >= 1"),
    (lambda d: d["scales"]["reduced"].update(budgets={"zz": 5}), "unknown arms ['zz']"),
    (lambda d: d["arms"][0].pop("env_id"), "arms[0] 'a': field 'env_id' missing"),
])
def test_bad_experiment_files_are_refused_by_field(tmp_path: Path, change, message: str) -> None:
    spec = _toy()
    change(spec)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_experiment(_write(tmp_path, spec))


def test_runs_resumes_skips_and_draws(tmp_path: Path) -> None:
    """Two arms (the second initialised from the first), two seeds: 400 env steps = 10 epochs of
    40 (1 worker x 2 rollouts x 2 cycles x 10 steps); then a larger budget resumes each run."""
    path = _write(tmp_path, _toy(budget=400))
    root = tmp_path / "runs"
    exp = load_experiment(path)
    rows = run_experiment(exp, "reduced", root)
    assert [(r["arm"], r["seed"], r["status"]) for r in rows] == [("a", 0, "done"), ("a", 1, "done"),
                                                                  ("b", 0, "done"), ("b", 1, "done")]
    assert all(r["epochs"] == 10 for r in rows)
    assert "--init-from" in rows[2]["command"] and str(root / "toy" / "reduced" / "a_s0") in rows[2]["command"]
    again = run_experiment(exp, "reduced", root, dry_run=True)
    assert {r["status"] for r in again} == {"done"}  # nothing left to train
    more = run_experiment(exp, "reduced", root, seeds=[0], budget=480, dry_run=True)
    assert {r["status"] for r in more} == {"resume"} and all("--resume" in r["command"] for r in more)

    only_b = run_experiment(exp, "reduced", root, seeds=[0], budget=480, dry_run=True, arms=["b"])
    assert [(r["arm"], r["status"]) for r in only_b] == [("b", "resume")]
    with pytest.raises(ValueError, match="no arm 'c'.*its arms: a, b"):
        run_experiment(exp, "reduced", root, dry_run=True, arms=["c"])
    assert main([str(path), "--root", str(root), "--seeds", "0", "--budget", "480"]) == 0
    with (root / "toy" / "reduced" / "a_s0" / "metrics.csv").open() as f:
        assert [int(r["epoch"]) for r in csv.DictReader(f)] == list(range(1, 13))  # resumed, not restarted
    with (root / "toy" / "reduced" / "curves.csv").open() as f:
        curves = list(csv.DictReader(f))
    # every run of the scale is drawn, not only the seeds just trained
    assert {(c["arm"], c["seed"]) for c in curves} == {("a", "0"), ("b", "0"), ("a", "1"), ("b", "1")}
    assert max(int(c["env_steps"]) for c in curves if c["seed"] == "0") == 480
    assert max(int(c["env_steps"]) for c in curves if c["seed"] == "1") == 400
    assert (root / "toy" / "reduced" / "figure.png").stat().st_size > 10_000
    with (root / "toy" / "reduced" / "summary.csv").open() as f:
        summary = {(r["arm"], r["seed"]): r for r in csv.DictReader(f)}
    assert set(summary) == {("a", "0"), ("b", "0"), ("a", "1"), ("b", "1")}
    assert summary[("a", "0")]["env_steps"] == "480" and summary[("a", "1")]["epochs"] == "10"


def test_milestones_are_each_runs_first_best_last_and_first_crossings() -> None:
    """The measures of claim 2: where a run starts (its first epoch) and the env steps at the
    first epoch that reached 0.75 and 0.95 (None where never), per arm and seed."""
    rows = [{"arm": a, "seed": s, "epoch": e, "env_steps": 100 * e, "success_rate": y} for a, s, e, y in
            [("pre", 0, 2, 0.8), ("pre", 0, 1, 0.7), ("pre", 0, 3, 0.96), ("pre", 0, 4, 0.9),
             ("scratch", 0, 1, 0.0), ("scratch", 0, 2, 0.75), ("scratch", 1, 1, 0.1)]]
    got = {(m["arm"], m["seed"]): m for m in milestones(rows)}
    assert got[("pre", 0)] == {"arm": "pre", "seed": 0, "epochs": 4, "env_steps": 400, "first_success": 0.7,
                               "best_success": 0.96, "final_success": 0.9, "best_success_high": None,
                               "final_success_high": None, "final_lift_rate": None,
                               "steps_to_0.75": 200, "steps_to_0.95": 300}
    # with the grasp measured: the best and last high-goal success and the last lift rate
    lifted = [{"arm": "g", "seed": 0, "epoch": e, "env_steps": e, "success_rate": 0.5, "success_high": h,
               "lift_rate": lr} for e, h, lr in ((1, 0.0, 0.1), (2, 0.6, 0.7), (3, 0.4, 0.5))]
    m = milestones(lifted)[0]
    assert (m["best_success_high"], m["final_success_high"], m["final_lift_rate"]) == (0.6, 0.4, 0.5)
    assert got[("scratch", 0)]["steps_to_0.75"] == 200 and got[("scratch", 0)]["steps_to_0.95"] is None
    assert got[("scratch", 1)]["steps_to_0.75"] is None and got[("scratch", 1)]["first_success"] == 0.1


def test_the_figure_has_a_panel_per_env(tmp_path: Path) -> None:
    """Pre-training draws the sphere arm and the two cylinder arms in panels of their own (each
    on its own env steps); one env keeps the single panel."""
    from PIL import Image

    spec = _toy()
    spec["arms"].append({**spec["arms"][0], "name": "c", "env_id": "policies.toy_env:PointGoalOther-v0"})
    exp = load_experiment(_write(tmp_path, spec))
    widths = {}
    for drawn in (("a", "b"), ("a", "b", "c")):
        runs = [r for r in plan(exp, "reduced", tmp_path / str(len(drawn)), [0]) if r.arm.name in drawn]
        for r in runs:
            r.out.mkdir(parents=True)
            (r.out / "metrics.csv").write_text("epoch,env_steps,success_rate,threshold\n1,40,0.5,\n2,80,0.8,\n")
        out = write_outputs(exp, "reduced", runs)
        widths[len(drawn)] = Image.open(out["figure"]).size[0]
        assert [m["arm"] for m in out["milestones"]] == list(drawn)
    assert widths[3] > 1.4 * widths[2]  # two panels side by side


def test_a_band_carries_only_runs_that_stopped_early() -> None:
    """Past a seed's last epoch its curve is carried on only if it stopped early (solved); a run
    not yet at the budget leaves a gap, and the mean there is the other seeds'."""
    rows = [{"seed": s, "env_steps": x, "success_rate": y} for s, x, y in
            [(0, 100, 0.2), (0, 200, 0.4), (1, 100, 0.0), (1, 200, 0.2), (1, 300, 0.6), (1, 400, 0.8)]]
    grid = np.array([100.0, 200.0, 300.0, 400.0])
    np.testing.assert_allclose(_band(rows, "success_rate", grid)[0], [0.2, 0.4, np.nan, np.nan])
    np.testing.assert_allclose(_band(rows, "success_rate", grid, {0})[0], [0.2, 0.4, 0.4, 0.4])


def test_drawn_seeds_are_the_scales_and_those_on_disk(tmp_path: Path) -> None:
    exp = load_experiment(_write(tmp_path, _toy()))
    base = tmp_path / "runs" / "toy" / "reduced"
    for name in ("a_s7", "b_s3", "b_sx", "a_s9"):  # a_s9 has no metrics.csv: no run
        (base / name).mkdir(parents=True)
    for name in ("a_s7", "b_s3", "b_sx"):
        (base / name / "metrics.csv").write_text("epoch\n")
    assert drawn_seeds(exp, "reduced", tmp_path / "runs", [5]) == [0, 1, 3, 5, 7]


def test_unknown_experiment_names_the_known_ones(capsys) -> None:
    assert main(["no_such_experiment", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "no experiment 'no_such_experiment'" in err and "orientation" in err


@pytest.mark.parametrize("name", PAPER + FALLBACKS if FULL else ("pretraining",))
def test_full_scale_configs_run_one_cycle_with_one_worker(tmp_path: Path, name: str) -> None:
    """The full-scale configs: each arm's config loads, its env builds and one cycle runs with 1
    worker (the pre-trained arm initialised from the sphere arm's check run). CI checks one
    experiment; ``DEXTGEN_FULL_TESTS=1`` all four."""
    rows = check(load_experiment(name), "full", tmp_path)
    assert rows and all(r["ok"] for r in rows), rows


def test_sigterm_stops_the_experiment_and_its_training_child(tmp_path: Path) -> None:
    """SIGTERM to `dextgen experiment` ends its `dextgen train` child too (no orphan holding the
    run's lock), with one line saying how to continue."""
    import signal
    import subprocess
    import sys
    import time

    spec = _toy(budget=400000)
    spec["arms"][0]["set"].update(cycles=50, n_batches=20, early_stop_success=None)  # still training at the signal
    path = _write(tmp_path, spec)
    root = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from policies.experiment import main; "
                             "sys.exit(main(sys.argv[1:]))", str(path), "--root", str(root), "--arms", "a",
                             "--seeds", "0"], stderr=subprocess.PIPE, text=True)
    run = root / "toy" / "reduced" / "a_s0"
    deadline = time.monotonic() + 240  # the first epoch of a loaded 2-core machine
    child = None
    while time.monotonic() < deadline and child is None:
        kids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        pids = kids.read_text().split() if kids.exists() else []
        if pids and (run / "metrics.csv").is_file():
            child = int(pids[0])
        time.sleep(0.2)
    assert child is not None, "the training child did not start its first epoch"
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM
    assert "stopped by SIGTERM" in err and "resumes it" in err and "Traceback" not in err, err
    time.sleep(0.5)
    assert not Path(f"/proc/{child}").exists() or "zombie" in Path(f"/proc/{child}/status").read_text(), \
        "the training child outlived the experiment"
    assert (run / "checkpoint.pt").is_file()
