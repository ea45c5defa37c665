"""``dextgen experiment``'s bad input: each gets one line naming what was wrong (no traceback,
nothing planned or written), and a Ctrl-C ends the runner and its training child with one line
saying how to continue."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from policies import experiment as E
from policies.experiment import check, load_experiment, main, plan, torchrun_command


def _toy(budget: int = 400) -> dict:
    arm = {"config": "configs/toy_point.yaml", "env_id": "policies.toy_env:PointGoal-v0",
           "set": {"threads": 1, "cycles": 2, "n_batches": 2, "test_episodes": 4, "episode_length": 10}}
    return {"name": "toy", "arms": [{"name": "a", **arm}, {"name": "b", **arm, "init_from": "a"}],
            "scales": {"reduced": {"workers": 1, "seeds": [0, 1], "budget": budget}}}


def _write(tmp_path: Path, spec: dict | str) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(spec if isinstance(spec, str) else yaml.safe_dump(spec))
    return path


def _error_line(capsys) -> str:
    """The one line ``main`` printed on stderr (it must be one, and no traceback)."""
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("flags, message", [
    (["--budget", "0"], "--budget: expected at least 1 env step, got 0"),
    (["--budget", "-100"], "--budget: expected at least 1 env step, got -100"),
    (["--seeds", "-1"], "--seeds: expected seeds >= 0, got -1"),
    (["--seeds", "0", "0"], "--seeds: seed 0 given twice"),
    (["--seeds", "0", "-1", "--check"], "--seeds: expected seeds >= 0, got -1"),
    (["--seeds", "-1", "--torchrun", "a"], "--seeds: expected seeds >= 0, got -1"),
    (["--torchrun", "zzz"], "experiment 'toy' has no arm 'zzz'; its arms: a, b"),
    (["--check", "--arms", "zzz"], "experiment 'toy' has no arm 'zzz'; its arms: a, b"),
    (["--torchrun", "a", "--scale", "huge"], "experiment 'toy' has no scale 'huge'; it has reduced"),
])
def test_bad_flags_are_refused_up_front_in_one_line(tmp_path: Path, capsys, monkeypatch, flags, message) -> None:
    """Before anything runs (``--check`` would train, ``--torchrun`` print a command that fails
    inside torchrun): exit 2 and one line naming the flag."""
    monkeypatch.setattr(E, "_train", lambda args: pytest.fail(f"trained despite bad flags: {args}"))
    path = _write(tmp_path, _toy())
    assert main([str(path), "--root", str(tmp_path / "runs"), "--dry-run", *flags]) == 2
    assert message in _error_line(capsys)
    assert not (tmp_path / "runs").exists()


def test_plan_refuses_a_budget_or_seeds_that_make_no_runs(tmp_path: Path) -> None:
    exp = load_experiment(_write(tmp_path, _toy()))
    with pytest.raises(ValueError, match="at least 1 env step, got 0"):
        plan(exp, "reduced", tmp_path, budget=0)
    with pytest.raises(ValueError, match="seeds >= 0, got -3"):
        plan(exp, "reduced", tmp_path, seeds=[-3])
    with pytest.raises(ValueError, match="seed 2 given twice"):
        plan(exp, "reduced", tmp_path, seeds=[2, 1, 2])


def test_torchrun_honours_the_budget(tmp_path: Path, capsys) -> None:
    """400 env steps an epoch of 40: 10 epochs; ``--budget 800``: 20."""
    path = _write(tmp_path, _toy())
    assert "--epochs 10" in torchrun_command(load_experiment(path), "reduced", "a", 0, tmp_path)
    assert main([str(path), "--torchrun", "a", "--seeds", "3", "--budget", "800"]) == 0
    out = capsys.readouterr().out
    assert "--seed 3" in out and "--epochs 20" in out


def test_check_honours_arms_and_the_first_seed(tmp_path: Path, monkeypatch, capsys) -> None:
    """``--check --arms b`` checks b and the arm it starts from (its policy starts b), not the
    others; ``--seeds 5`` checks seed 5."""
    spec = _toy()
    spec["arms"].append({**spec["arms"][0], "name": "c"})
    path = _write(tmp_path, spec)
    trained = []

    def fake_train(args):
        out = Path(args[args.index("--out") + 1])
        trained.append((out.name, args[args.index("--seed") + 1]))
        out.mkdir(parents=True)
        (out / "policy.pt").write_bytes(b"x")
        return 0

    monkeypatch.setattr(E, "_train", fake_train)
    assert main([str(path), "--check", "--arms", "b", "--seeds", "5"]) == 0
    assert trained == [("a_s5", "5"), ("b_s5", "5")]
    assert [ln.split()[0] for ln in capsys.readouterr().out.splitlines()] == ["a", "b"]
    trained.clear()
    rows = check(load_experiment(path), "reduced", tmp_path / "c", arms=["c"])
    assert trained == [("c_s0", "0")] and [r["arm"] for r in rows] == ["c"]


@pytest.mark.parametrize("change, message", [
    (lambda d: d["arms"][0].update(name="../x"), "arms[0]: name '../x'"),
    (lambda d: d["arms"][1].update(name="a/b"), "arms[1]: name 'a/b'"),
    (lambda d: d["arms"][0].update(name=""), "arms[0]: name ''"),
    (lambda d: d["arms"][0].update(name=".hidden"), "arms[0]: name '.hidden'"),
    (lambda d: d.update(name="../../etc"), "name '../../etc'"),
    (lambda d: d["scales"].update({"../up": d["scales"]["reduced"]}), "scales: name '../up'"),
    (lambda d: d.update(arms=[1, 2]), "arms[0]: expected a mapping (name, config, env_id, ...), got 1"),
    (lambda d: d.update(arms=[]), "arms: expected at least one arm"),
    (lambda d: d["arms"][0].update(env_kwargs=[1]), "arms[0] 'a': field 'env_kwargs' expected a mapping, got [1]"),
    (lambda d: d["arms"][0].update(set="x"), "arms[0] 'a': field 'set' expected a mapping, got 'x'"),
    (lambda d: d["arms"][1].update(init_from=3), "arms[1] 'b': field 'init_from' expected str, got 3"),
    (lambda d: d.update(scales={"reduced": 5}), "scales.reduced: expected a mapping"),
    (lambda d: d["scales"]["reduced"].update(seeds=[0, -1]), "distinct integer seeds >= 0"),
    (lambda d: d["scales"]["reduced"].update(seeds=[1, 1]), "distinct integer seeds >= 0"),
    (lambda d: d["scales"]["reduced"].update(budgets={"a": "lots"}), "budgets.a: expected an integer >= 1"),
    (lambda d: d["scales"]["reduced"].update(hosts=3), "hosts: expected an integer >= 1 that divides"),
    # a misspelt field would be ignored and the arm run with the default: refused by name
    (lambda d: d.update(titel="x"), "unknown field 'titel' (known fields: name, title, claim, figure, arms"),
    (lambda d: d["arms"][1].update(envkwargs={}), "arms[1] 'b': unknown field 'envkwargs' (known fields: name,"),
    (lambda d: d["scales"]["reduced"].update(seed=[0]), "scales.reduced: unknown field 'seed' (known fields:"),
    (lambda d: d.update(figure={"treshold": True}), "figure: unknown field 'treshold'"),
    (lambda d: d.update(figure={"threshold": "yes"}), "figure: field 'threshold' expected bool, got 'yes'"),
    (lambda d: d.update(title=["a"]), "field 'title' expected str, got ['a']"),
    (lambda d: d["arms"].append({**d["arms"][0]}), "arms: names must differ, got 'a' more than once"),
    (lambda d: d["arms"][0].update(config="configs/no_such.yaml"), "arms[0] 'a': config 'configs/no_such.yaml': "
                                                                   "no such file"),
    (lambda d: d["arms"][1].update(set={"demos": "nowhere/demos.npz"}), "arms[1] 'b': set.demos 'nowhere/demos.npz': "
                                                                      "no such file"),
    # the arm's overrides are the trainer's fields, checked when the file is read (not hours later)
    (lambda d: d["arms"][1].update(set={"batchsize": 8}), "arm 'b': set: unknown field 'batchsize' (known fields:"),
    (lambda d: d["scales"]["reduced"].update(set={"cycle": 1}), "scales.reduced.set: unknown field 'cycle'"),
    (lambda d: d["arms"][0].update(set={"cycles": "many"}),
     "arm 'a' at scale 'reduced': set: field 'cycles' expected"),
])
def test_bad_experiment_files_name_the_file_and_the_field(tmp_path: Path, capsys, change, message: str) -> None:
    """Names become folders under ``--root``: only plain names (no ``/``, not starting with
    ``.``, not empty); every field of the wrong shape is one line, not a traceback."""
    spec = _toy()
    change(spec)
    path = _write(tmp_path, spec)
    with pytest.raises(ValueError) as e:
        load_experiment(path)
    assert str(e.value).startswith(f"{path}: ") and message in str(e.value), str(e.value)
    assert main([str(path), "--root", str(tmp_path / "runs"), "--dry-run"]) == 2
    assert message in _error_line(capsys)
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("text, where", [
    ("name: toy\narms: [\n  {name: a\n", "line 4"),
    ("name: toy\n  arms: 1\n", "line 2, column 7"),
    ("- 1\n- 2\n", "expected a mapping"),
    (b"name: \xff\n", "not UTF-8"),
])
def test_an_experiment_file_that_is_not_yaml_is_one_line(tmp_path: Path, capsys, text, where: str) -> None:
    path = tmp_path / "exp.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    assert main([str(path), "--dry-run"]) == 2
    line = _error_line(capsys)
    assert str(path) in line and where in line, line


@pytest.mark.parametrize("text, what", [
    ("epoch,env_steps,success_rate\n1,40,0.5\n2,80,abc\n", "line 3: success_rate 'abc' is not a number"),
    ("epoch,env_steps,success_rate\n1,40,0.5\n2,80\n", "line 3: success_rate missing"),
    ("epoch,env_steps,success_rate\n1.5,40,0.5\n", "line 2: epoch '1.5' is not an integer"),
    ("epoch,success\n1,0.5\n", "no column env_steps, success_rate"),
    ("epoch,env_steps,success_rate,lift_rate\n1,40,0.5,high\n", "line 2: lift_rate 'high' is not a number"),
    ("epoch,env_steps,success_rate\n1,40,0.5\x00\n", "line 2: success_rate '0.5\\x00' is not a number"),
    (b"\x1f\x8b\x08\x00\xff\xfe", "not a CSV file of epochs"),  # (a gzip file)
])
def test_a_corrupt_metrics_csv_is_named(tmp_path: Path, capsys, text: str | bytes, what: str) -> None:
    """Planning reads each run's last epoch, drawing every epoch: either names the file and what
    is wrong in it, and leaves it as it was."""
    path = _write(tmp_path, _toy())
    root = tmp_path / "runs"
    metrics = root / "toy" / "reduced" / "a_s0" / "metrics.csv"
    metrics.parent.mkdir(parents=True)
    data = text if isinstance(text, bytes) else text.encode()
    metrics.write_bytes(data)
    for flag in ("--dry-run", "--plot-only"):
        assert main([str(path), "--root", str(root), flag]) == 2
        line = _error_line(capsys)
        assert f"{metrics}: {what}" in line, line
    assert metrics.read_bytes() == data
    assert not (root / "toy" / "reduced" / "curves.csv").exists()


def _run_folder(root: Path, name: str, **files: str) -> Path:
    out = root / "toy" / "reduced" / name
    out.mkdir(parents=True)
    for f, text in files.items():
        (out / f.replace("_", ".")).write_text(text)
    return out


METRICS = "epoch,env_steps,success_rate\n1,40,0.5\n"


@pytest.mark.parametrize("flag", ["--dry-run", "--plot-only"])
def test_a_folder_that_is_not_the_arms_run_is_refused(tmp_path: Path, capsys, monkeypatch, flag: str) -> None:
    """``ROOT/toy/reduced/a_s0`` holding a run of another env (a ``--root`` shared with other
    runs): neither resumed nor drawn as arm a's, and nothing is written."""
    monkeypatch.setattr(E, "_train", lambda args: pytest.fail(f"trained: {args}"))
    root = tmp_path / "runs"
    out = _run_folder(root, "a_s0", config_yaml="env_id: DextGen/BarrettSphere-v2\nseed: 0\n", metrics_csv=METRICS)
    assert main([str(_write(tmp_path, _toy())), "--root", str(root), flag]) == 2
    line = _error_line(capsys)
    assert f"{out}: holds a run of DextGen/BarrettSphere-v2 seed 0, not of arm 'a' (policies.toy_env:PointGoal-v0 " \
           "seed 0)" in line, line
    assert sorted(p.name for p in out.parent.iterdir()) == ["a_s0"]


def test_a_run_folder_that_is_a_file_or_cannot_resume_is_refused(tmp_path: Path, capsys, monkeypatch) -> None:
    """A file where a run folder goes, and a folder with a run's metrics but no checkpoint (a
    fresh run would overwrite them): refused before anything trains, each by name."""
    monkeypatch.setattr(E, "_train", lambda args: pytest.fail(f"trained: {args}"))
    root = tmp_path / "runs"
    path = _write(tmp_path, _toy())
    (root / "toy" / "reduced").mkdir(parents=True)
    (root / "toy" / "reduced" / "b_s1").write_text("x")
    assert main([str(path), "--root", str(root)]) == 2
    assert f"{root / 'toy' / 'reduced' / 'b_s1'}: a file, where the run folder of arm 'b' seed 1 goes" \
        in _error_line(capsys)
    (root / "toy" / "reduced" / "b_s1").unlink()
    out = _run_folder(root, "a_s1", metrics_csv=METRICS)
    assert main([str(path), "--root", str(root)]) == 2
    assert f"{out}: holds files of a run (metrics.csv) but no checkpoint.pt" in _error_line(capsys)


def test_a_pretrained_arm_without_its_source_run_is_refused_up_front(tmp_path: Path, capsys, monkeypatch) -> None:
    """``--arms c b`` where b starts from a's run and a has not run: an error naming the missing
    run before anything trains (not after arm c, which runs first, trained for hours)."""
    monkeypatch.setattr(E, "_train", lambda args: pytest.fail(f"trained: {args}"))
    spec = _toy()
    spec["arms"].insert(0, {**spec["arms"][0], "name": "c"})
    root = tmp_path / "runs"
    assert main([str(_write(tmp_path, spec)), "--root", str(root), "--arms", "c", "b"]) == 2
    line = _error_line(capsys)
    assert f"arm 'b' seed 0 starts from arm 'a''s run {root / 'toy' / 'reduced' / 'a_s0'}, which has no " \
           "checkpoint.pt (--init-from reads the networks and normalisers there); train that arm first" in line, line
    # a finished source run with its policy.pt only (as docs/results keeps them) has no critic to start from
    (root / "toy" / "reduced" / "a_s0").mkdir(parents=True)
    (root / "toy" / "reduced" / "a_s0" / "policy.pt").write_bytes(b"x")
    assert main([str(_write(tmp_path, spec)), "--root", str(root), "--arms", "c", "b"]) == 2
    assert "which has no checkpoint.pt" in _error_line(capsys)


def test_plot_only_with_no_runs_writes_nothing(tmp_path: Path, capsys) -> None:
    root = tmp_path / "runs"
    _run_folder(root, "a_s0", metrics_csv="epoch,env_steps,success_rate\n")  # started, no epoch yet
    assert main([str(_write(tmp_path, _toy())), "--root", str(root), "--plot-only"]) == 2
    line = _error_line(capsys)
    assert "nothing to draw: no run of experiment 'toy' at scale 'reduced'" in line, line
    assert sorted(p.name for p in (root / "toy" / "reduced").iterdir()) == ["a_s0"]


def test_a_run_folder_or_a_training_config_is_not_an_experiment(tmp_path: Path, capsys) -> None:
    """Given where an experiment file is expected, each is named for what it is."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text("env_id: policies.toy_env:PointGoal-v0\nseed: 0\n")
    assert main([str(run), "--dry-run"]) == 2
    assert f"{run}: a run folder, not an experiment file" in _error_line(capsys)
    assert main([str(run / "config.yaml"), "--dry-run"]) == 2
    assert f"{run / 'config.yaml'}: a training config (dextgen train --config), not an experiment file" \
        in _error_line(capsys)


def test_an_interrupt_outside_a_run_is_one_line(tmp_path: Path, capsys, monkeypatch) -> None:
    """A Ctrl-C while the runner plans or draws (no training child then): exit 130 and one line."""
    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(E, "write_outputs", interrupted)
    assert main([str(_write(tmp_path, _toy())), "--root", str(tmp_path / "runs"), "--plot-only"]) == 130
    line = _error_line(capsys)
    assert "stopped by SIGINT" in line and "the same command" in line, line


def _pgid(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[2])


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_ctrl_c_stops_the_experiment_and_its_child_with_one_line(tmp_path: Path) -> None:
    """A terminal's Ctrl-C sends SIGINT to its foreground process group: the training child is
    in a group of its own, so it is stopped once, by the runner (as SIGTERM: no traceback of
    its own), and the runner says in one line how to continue; no process is left."""
    spec = _toy(budget=400000)
    path = _write(tmp_path, spec)
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from policies.experiment import main; "
                             "sys.exit(main(sys.argv[1:]))", str(path), "--root", str(tmp_path / "runs"),
                             "--arms", "a", "--seeds", "0"], stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # the job a shell would run in the foreground
    try:
        deadline = time.monotonic() + 60
        child = None
        while time.monotonic() < deadline and child is None:
            kids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
            pids = kids.read_text().split() if kids.exists() else []
            child = int(pids[0]) if pids else None
            time.sleep(0.1)
        assert child is not None, "the training child did not start"
        assert _pgid(child) != _pgid(proc.pid), "the child would get the terminal's SIGINT too"
        time.sleep(1.0)  # the child is importing torch: a SIGINT there is a KeyboardInterrupt traceback
        os.killpg(proc.pid, signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signal.SIGINT
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "stopped by SIGINT" in lines[-1] and "the same command" in lines[-1], err
    time.sleep(0.5)
    assert not Path(f"/proc/{child}").exists() or "zombie" in Path(f"/proc/{child}/status").read_text(), \
        "the training child outlived the experiment"
