"""Reliability of the trainer's commands: config ranges, valid JSON, a run owning its folder
(lock, worker files committed with the checkpoint, workers ending with their launcher or a
stopped peer), clear messages instead of tracebacks."""

import errno
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from policies import cli
from policies.checkpoint import load_file
from policies.evaluate import evaluate, load_policy
from policies.config import TrainConfig, load_config
from policies.train import train

POINT = "policies.toy_env:PointGoal-v0"
ORIENT = "policies.toy_env:PointGoalOrient-v0"
ROOT = Path(__file__).parents[1]
LAUNCH = "import sys; from policies.cli import train_main; sys.exit(train_main(sys.argv[1:]))"


def _tiny(**kw) -> TrainConfig:
    base = dict(env_id=POINT, epochs=2, cycles=2, rollouts_per_worker=2, envs_per_worker=2, n_batches=3,
                batch_size=16, test_episodes=2, buffer_size=2000, hidden=[8], progress=False,
                tensorboard=False, threads=1, early_stop_success=None)
    base.update(kw)
    return TrainConfig.from_dict(base)


def _strict_json(text: str):
    """``json.loads`` that refuses NaN / Infinity (not JSON)."""
    def bad(c):
        raise ValueError(f"not JSON: {c}")
    return json.loads(text, parse_constant=bad)


def _tiny_args(out) -> list[str]:
    return ["--env", POINT, "--epochs", "1", "--cycles", "1", "--batches", "2", "--batch-size", "8",
            "--test-episodes", "2", "--set", "hidden=[8]", "--set", "buffer_size=500", "--no-progress",
            "--no-tensorboard", "--threads", "1", "--out", str(out)]


@pytest.fixture(scope="module")
def point_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("point") / "run"
    train(_tiny(epochs=1), run)
    return run


# ---------------------------------------------------------------------------------------
# 1. Config ranges; no NaN in JSON
# ---------------------------------------------------------------------------------------
BAD_VALUES = [
    ("batch_size", 0), ("batch_size", -4), ("lr_actor", 0.0), ("lr_critic", -1e-3), ("lr_actor", float("nan")),
    ("gamma", 0.0), ("gamma", 1.0), ("gamma", 1.5), ("polyak_tau", 0.0), ("polyak_tau", 1.2),
    ("buffer_size", 0), ("replay_k", -1.0), ("epochs", 0), ("epochs", -3), ("test_episodes", 0),
    ("cycles", 0), ("n_batches", 0), ("rollouts_per_worker", 0), ("envs_per_worker", 0),
    ("random_eps", 1.5), ("random_eps", -0.1), ("early_stop_success", 2.0), ("curriculum_success", -0.5),
    ("noise_eps", -0.2), ("clip_obs", 0.0), ("precision", "fp16"), ("hidden", []), ("hidden", [0, 8]),
    ("threads", -1), ("time_limit_s", -1.0), ("target_clip", [0, -1]), ("compile", "maybe"),
]


@pytest.mark.parametrize("field,value", BAD_VALUES, ids=[f"{f}={v}" for f, v in BAD_VALUES])
def test_out_of_range_config_is_refused_before_anything_is_written(tmp_path, field, value):
    with pytest.raises(ValueError, match=f"'{field}' expected"):
        load_config(None, {field: value})
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=f"'{field}' expected"):
        train(_tiny(**{field: value}), out)
    assert not out.exists()


def test_buffer_smaller_than_an_episode_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"'buffer_size' expected at least one episode \(10 transitions"):
        train(_tiny(buffer_size=5), tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("flags,field", [(["--batch-size", "0"], "batch_size"), (["--epochs", "-3"], "epochs"),
                                         (["--set", "gamma=1"], "gamma"), (["--set", "precision=fp8"], "precision")])
def test_cli_refuses_bad_ranges_without_json_or_folder(tmp_path, capsys, flags, field):
    out = tmp_path / "run"
    args = [a for a in _tiny_args(out) if True]
    assert cli.train_main(args + flags + ["--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and f"'{field}'" in cap.err and "Traceback" not in cap.err
    assert not out.exists()


def test_json_outputs_hold_no_nan(tmp_path, capsys, point_run):
    from policies.jsonout import dumps

    assert _strict_json(dumps({"a": float("nan"), "b": [1.0, float("inf")], "c": np.float32("nan")})) == {
        "a": None, "b": [1.0, None], "c": None}
    # a resume with no epoch left reports the last epoch's success, not NaN
    run = tmp_path / "r"
    assert cli.train_main(_tiny_args(run) + ["--json"]) == 0
    capsys.readouterr()
    assert cli.train_main(["--resume", str(run), "--no-progress", "--json"]) == 0
    summary = _strict_json(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["epochs"] == 1 and math.isfinite(summary["success_rate"])
    assert cli.eval_main(["--policy", str(point_run), "--episodes", "2", "--json"]) == 0
    _strict_json(capsys.readouterr().out)


# ---------------------------------------------------------------------------------------
# 2. A run owns its folder
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["policy.pt", "metrics.csv"])
def test_out_with_run_files_but_no_checkpoint_is_refused(tmp_path, name):
    out = tmp_path / "run"
    out.mkdir()
    (out / name).write_bytes(b"precious")
    with pytest.raises(ValueError, match=f"already holds files of a run.*{name}"):
        train(_tiny(epochs=1), out)
    assert (out / name).read_bytes() == b"precious" and sorted(p.name for p in out.iterdir()) == [name]


def test_resume_and_init_from_exclude_each_other(tmp_path, capsys, point_run):
    assert cli.train_main(["--resume", str(point_run), "--init-from", str(point_run)]) == 2
    assert "exclude each other" in capsys.readouterr().err
    with pytest.raises(ValueError, match="exclude each other"):
        train(_tiny(), point_run, resume=point_run, init_from=point_run)


def _fsync_fails_for(monkeypatch, name: str):
    """Make ``os.fsync`` of a temporary file of ``name`` raise ENOSPC (a full disk)."""
    real = os.fsync

    def fsync(fd):
        if name in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc")
def test_crash_between_worker_file_and_checkpoint_keeps_the_replay(tmp_path, monkeypatch):
    """The worker file of epoch 2 is written, the checkpoint of epoch 2 is not: the resume
    continues from epoch 1 with epoch 1's replay buffer, exactly as an uninterrupted run."""
    full, part = tmp_path / "full", tmp_path / "part"
    train(_tiny(seed=4), full)
    train(_tiny(seed=4), part, stop_after_epochs=1)
    with monkeypatch.context() as m:
        _fsync_fails_for(m, "checkpoint.pt")
        with pytest.raises(Exception):
            train(_tiny(seed=4), part, resume=part)
    assert load_file(part / "checkpoint.pt", "checkpoint", weights_only=False)["epoch"] == 1
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "resuming with an empty replay buffer"
        train(_tiny(seed=4), part, resume=part)
    a, b = load_policy(full), load_policy(part)
    for x, y in zip(a.actor.parameters(), b.actor.parameters()):
        assert torch.equal(x, y)
    last = load_file(part / "worker_0.e2.pt", "worker", weights_only=False)
    # what is left: the last worker file and the earlier ones whose episodes it still needs
    assert sorted(p.name for p in part.glob("worker_*")) == sorted([n for n, _ in last["replay_chain"]] +
                                                                   ["worker_0.e2.pt"])


def _train_files(run: Path) -> list[str]:
    return sorted(p.name for p in run.glob("worker_*"))


def test_worker_files_hold_one_epoch_of_episodes_and_a_resume_rebuilds_the_buffer(tmp_path):
    """Each worker file saves the episodes stored in its epoch, not the whole buffer; files
    whose episodes later ones overwrote are removed; a resume from the chain continues
    exactly as the uninterrupted run (here the ring wraps after two epochs)."""
    # 2 envs x 2 rollouts = 4 episodes of T = 10 an epoch; 90 transitions: 9 slots
    cfg = dict(seed=5, epochs=5, buffer_size=90)
    full, part = tmp_path / "full", tmp_path / "part"
    train(_tiny(**cfg), full)
    ws = load_file(full / "worker_0.e5.pt", "worker", weights_only=False)
    assert len(ws["replay"]["lengths"]) == 4  # one epoch's episodes
    assert ws["replay_chain"] == [("worker_0.e3.pt", 4), ("worker_0.e4.pt", 4)]  # e1, e2 fully overwritten
    assert _train_files(full) == ["worker_0.e3.pt", "worker_0.e4.pt", "worker_0.e5.pt"]
    train(_tiny(**cfg), part, stop_after_epochs=3)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "resuming with an empty replay buffer"
        train(_tiny(**cfg), part, resume=part)
    for x, y in zip(load_policy(full).actor.parameters(), load_policy(part).actor.parameters()):
        assert torch.equal(x, y)
    assert _train_files(part) == _train_files(full)


def test_resume_from_a_whole_buffer_file_of_an_older_run(tmp_path):
    """Runs written before the deltas saved the whole buffer, without slots or a chain: they
    resume exactly, and the next files are deltas on top of that file."""
    cfg = dict(seed=6, epochs=3, buffer_size=90)
    full, part = tmp_path / "full", tmp_path / "part"
    train(_tiny(**cfg), full)
    train(_tiny(**cfg), part, stop_after_epochs=2)
    old = load_file(part / "worker_0.e2.pt", "worker", weights_only=False)
    whole = dict(old["replay"])  # rebuild what the older format held: the filled slots 0 .. n - 1
    from policies.her import HERReplayBuffer

    buf = HERReplayBuffer(*whole["dims"], whole["T"], whole["capacity"] * whole["T"])
    buf.load_state_dict(load_file(part / "worker_0.e1.pt", "worker", weights_only=False)["replay"])
    buf.load_state_dict(whole)
    legacy = buf.state_dict()
    for k in ("slots", "stored"):
        del legacy[k]
    old["replay"] = legacy
    del old["replay_chain"]
    (part / "worker_0.e1.pt").unlink()
    from policies.checkpoint import atomic_torch_save

    atomic_torch_save({k: v for k, v in old.items() if k not in ("format_version", "kind")},
                      part / "worker_0.e2.pt", "worker")
    train(_tiny(**cfg), part, resume=part)
    for x, y in zip(load_policy(full).actor.parameters(), load_policy(part).actor.parameters()):
        assert torch.equal(x, y)
    ws = load_file(part / "worker_0.e3.pt", "worker", weights_only=False)
    assert len(ws["replay"]["lengths"]) == 4 and [n for n, _ in ws["replay_chain"]] == ["worker_0.e2.pt"]


def test_a_missing_earlier_worker_file_warns_and_resumes_with_an_empty_buffer(tmp_path):
    run = tmp_path / "run"
    train(_tiny(seed=7, epochs=3, buffer_size=1000), run, stop_after_epochs=2)
    (run / "worker_0.e1.pt").unlink()
    with pytest.warns(UserWarning, match=r"worker_0\.e1\.pt: not found; resuming epoch 2 with an empty replay"):
        train(_tiny(seed=7, epochs=3, buffer_size=1000), run, resume=run)
    assert load_file(run / "checkpoint.pt", "checkpoint", weights_only=False)["epoch"] == 3


def test_an_unreadable_earlier_worker_file_stops_the_resume_naming_it(tmp_path):
    run = tmp_path / "run"
    train(_tiny(seed=7, epochs=3, buffer_size=1000), run, stop_after_epochs=2)
    (run / "worker_0.e1.pt").write_bytes(b"not a torch file")
    before = (run / "checkpoint.pt").read_bytes()
    with pytest.raises(ValueError, match=r"worker_0\.e1\.pt: cannot be read as a worker file"):
        train(_tiny(seed=7, epochs=3, buffer_size=1000), run, resume=run)
    assert (run / "checkpoint.pt").read_bytes() == before  # nothing written over


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc")
def test_full_disk_during_checkpoint_gives_a_message_and_keeps_the_previous(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    assert cli.train_main(_tiny_args(run)) == 0
    before = (run / "checkpoint.pt").read_bytes()
    capsys.readouterr()
    _fsync_fails_for(monkeypatch, "checkpoint.pt")
    assert cli.train_main(["--resume", str(run), "--epochs", "2", "--no-progress", "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "Traceback" not in cap.err
    assert "No space left on device" in cap.err and "previous checkpoint (epoch 1) is intact" in cap.err
    assert (run / "checkpoint.pt").read_bytes() == before
    assert not list(run.glob(".*.tmp"))
    assert load_file(run / "checkpoint.pt", "checkpoint", weights_only=False)["epoch"] == 1


def _long_run_cmd(out, workers: int) -> list[str]:
    return [sys.executable, "-c", LAUNCH, "--workers", str(workers), "--env", POINT, "--epochs", "100000",
            "--cycles", "1", "--batches", "1", "--batch-size", "8", "--test-episodes", "2",
            "--set", "hidden=[8]", "--set", "buffer_size=500", "--set", "early_stop_success=null",
            "--no-progress", "--no-tensorboard", "--threads", "1", "--out", str(out)]


def _env() -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    for k in ("WORLD_SIZE", "RANK", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT", "DEXTGEN_LAUNCHER_PID"):
        env.pop(k, None)
    return env


def _children() -> dict[int, int]:
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            out[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    return out


def _descendants(pid: int) -> list[int]:
    ppids = _children()
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in ppids.items() if pp == p]
        found += kids
        todo += kids
    return found


def _alive(pid: int) -> bool:
    from policies.liveness import process_state

    return process_state(pid) not in (None, "Z", "X")


def _wait_for(pred, timeout: float, what: str):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def _start(out, workers: int) -> subprocess.Popen:
    p = subprocess.Popen(_long_run_cmd(out, workers), cwd=ROOT, env=_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: (out / "checkpoint.pt").exists() or p.poll() is not None, 240, "the first checkpoint")
    except AssertionError:
        p.kill()
        raise
    assert p.poll() is None, p.stderr.read()[-3000:]
    return p


def _kill_all(pids):
    for pid in pids:  # only the processes this test started
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL], ids=["TERM", "INT", "KILL"])
def test_killing_the_launcher_ends_its_workers(tmp_path, sig):
    out = tmp_path / "run"
    p = _start(out, 2)
    _wait_for(lambda: sum("policies.worker" in _cmdline(d) for d in _descendants(p.pid)) >= 2, 60, "2 workers")
    tree = _descendants(p.pid)
    try:
        os.kill(p.pid, sig)
        p.wait(timeout=60)
        _wait_for(lambda: not any(_alive(d) for d in tree), 45, f"workers {tree} to end")
        mtime = (out / "checkpoint.pt").stat().st_mtime
        time.sleep(1.0)
        assert (out / "checkpoint.pt").stat().st_mtime == mtime  # nothing writes any more
    finally:
        _kill_all([p.pid, *tree])
        p.communicate()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_stopped_worker_ends_the_run_within_60_s(tmp_path):
    out = tmp_path / "run"
    p = _start(out, 2)
    tree = []
    try:
        _wait_for(lambda: sum("policies.worker" in _cmdline(d) for d in _descendants(p.pid)) >= 2, 60, "2 workers")
        tree = _descendants(p.pid)
        workers = [d for d in tree if "policies.worker" in _cmdline(d) and "torch.distributed.run" not in _cmdline(d)]
        t0 = time.monotonic()
        os.kill(workers[-1], signal.SIGSTOP)
        _, err = p.communicate(timeout=90)
        took = time.monotonic() - t0
        assert p.returncode != 0
        assert took < 60, took
        assert "has been stopped" in err, err[-3000:]
        _wait_for(lambda: not any(_alive(d) for d in tree), 30, "every process of the run to end")
    finally:
        _kill_all([p.pid, *tree])
        if p.poll() is None:
            p.communicate()


def test_watchdog_sees_a_stopped_peer_and_a_dead_launcher():
    from policies.liveness import Watchdog

    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        wd = Watchdog(0, {1: child.pid}, stop_timeout_s=0.5, launcher_pid=os.getpid())
        seen: dict = {}
        assert wd.check_once(seen, 0.0) is None
        os.kill(child.pid, signal.SIGSTOP)
        _wait_for(lambda: Path(f"/proc/{child.pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "T", 10,
                  "the stopped state")
        assert wd.check_once(seen, 100.0) is None  # stopped, not yet for long
        msg = wd.check_once(seen, 101.0)
        assert "worker 1" in msg and "stopped" in msg
        assert child.wait(timeout=10) == -signal.SIGTERM  # ended, not left stopped
        dead = subprocess.Popen([sys.executable, "-c", "pass"])
        dead.wait()
        assert "launcher" in Watchdog(0, {}, launcher_pid=dead.pid).check_once({}, 0.0)
    finally:
        _kill_all([child.pid])
        child.wait()


def test_lock_refuses_a_second_run_and_a_stale_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "run"
    p = _start(out, 1)
    try:
        assert (out / ".lock").exists()
        with pytest.raises(ValueError, match=f"in use by another training process \\(pid {p.pid}"):
            train(_tiny(), out, resume=out)
        assert cli.train_main(["--resume", str(out), "--no-progress"]) == 2
        assert "in use by another training process" in capsys.readouterr().err
        with pytest.raises(ValueError, match="in use by another training process"):
            train(_tiny(), out)
    finally:
        p.kill()
        p.communicate()
    assert (out / ".lock").exists()  # left behind by the killed process: stale
    done = load_file(out / "checkpoint.pt", "checkpoint", weights_only=False)["epoch"]
    with pytest.warns(UserWarning, match=f"took over the lock of a process that has ended \\(pid {p.pid}"):
        assert cli.train_main(["--resume", str(out), "--epochs", str(done + 1), "--no-progress"]) == 0
    assert load_file(out / "checkpoint.pt", "checkpoint", weights_only=False)["epoch"] == done + 1
    assert not (out / ".lock").exists()  # released at the end


# ---------------------------------------------------------------------------------------
# 3. Clear messages instead of tracebacks
# ---------------------------------------------------------------------------------------
def test_unknown_env_id_lists_the_namespace_ids(tmp_path, capsys):
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=r"'DextGen/NoSuchTask-v1': not a registered Gymnasium id.*"
                                         r"registered DextGen ids: .*DextGen/ParallelJawReach-v2"):
        train(_tiny(env_id="DextGen/NoSuchTask-v1"), out)
    assert not out.exists()
    args = _tiny_args(out)
    args[1] = "policies.toy_env:NoSuchEnv-v0"
    assert cli.train_main(args) == 2
    err = capsys.readouterr().err
    assert "NoSuchEnv-v0" in err and "not a registered Gymnasium id" in err and "Traceback" not in err
    assert not out.exists()


def test_bad_env_kwargs_are_named(tmp_path, capsys):
    with pytest.raises(ValueError, match=r"bad env_kwargs \{\"colour\": 1\}.*colour"):
        train(_tiny(env_kwargs={"colour": 1}), tmp_path / "run")
    with pytest.raises(ValueError, match=r"orientation_repr"):
        train(_tiny(env_id=ORIENT, env_kwargs={"orientation_repr": "quat"}), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_policy_of_another_env_is_refused(point_run, capsys):
    pol = load_policy(point_run)
    with pytest.raises(ValueError, match=r"does not fit this policy, trained on policies.toy_env:PointGoal-v0"):
        evaluate(pol, episodes=2, env_id=ORIENT)
    assert cli.eval_main(["--policy", str(point_run), "--env", ORIENT, "--episodes", "2", "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "does not fit this policy" in cap.err
    from policies.rollout import make_env

    env = make_env(ORIENT)  # what `dextgen render --checkpoint RUN --env ...` feeds policy.act
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="is this the env it was trained on"):
        pol.act(obs)


@pytest.mark.parametrize("episodes", ["0", "-2"])
def test_eval_needs_at_least_one_episode(point_run, capsys, episodes):
    assert cli.eval_main(["--policy", str(point_run), "--episodes", episodes, "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "--episodes" in cap.err and "Traceback" not in cap.err


def test_train_help_lists_workers(capsys):
    with pytest.raises(SystemExit) as e:
        cli.train_main(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "--workers N" in text and text.startswith("usage: dextgen train")


def test_shm_barrier_waits_without_burning_a_core():
    """A worker waiting at the shared-memory barrier for a missing one sleeps, and gives up
    with the missing worker's rank."""
    from policies.shm_reduce import SharedMemoryAllReduce

    r = SharedMemoryAllReduce.__new__(SharedMemoryAllReduce)  # the barrier alone, no process group
    r.rank, r.world, r.timeout_s, r._gen = 0, 2, 1.5, 1
    r._flags = np.zeros(4, np.float32)
    cpu0, t0 = time.process_time(), time.monotonic()
    with pytest.raises(RuntimeError, match=r"worker\(s\) \[1\] did not arrive within 2 s"):
        r._barrier(0)
    assert time.monotonic() - t0 >= 1.5
    assert time.process_time() - cpu0 < 0.5  # mostly asleep
    assert SharedMemoryAllReduce.__init__.__defaults__[-1] <= 60
