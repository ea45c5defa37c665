"""dextgen-retarget and the eigengrasp files under input that is wrong or a run that is stopped:
a stopped run leaves no process and no temporary file and says how to go on; a value Python
would take for another (``True`` for 1) is refused; errors name what the user gave."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dextgen import retarget_cli as cli
from dextgen.retarget_cli import main
from dextgen_ctrl.hand_maps import EigengraspFileError, Eigengrasps, default_eigengrasp_file, load_eigengrasps
from retargeting.human_hand import synthetic_grasps

# --------------------------------------------------------------------------- a stopped run


def _stat(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command name (state first, parent second)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[-1].split()
    except OSError:
        return None
    return fields if len(fields) >= 2 else None  # (empty for a process that is going)


def _descendants(pid: int) -> list[int]:
    """The pids below ``pid`` (children, their children, ...), from /proc."""
    parents = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (fields := _stat(int(name))) is not None:
            parents[int(name)] = int(fields[1])
    found, todo = [], [pid]
    while todo:
        top = todo.pop()
        kids = [p for p, parent in parents.items() if parent == top]
        found += kids
        todo += kids
    return found


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, dead and not yet reaped, does not)."""
    fields = _stat(pid)
    return fields is not None and fields[0] != "Z"


def _ready_worker(pid: int) -> bool:
    """Whether ``pid`` is a pool worker past its start: it ignores SIGINT and blocks none of
    the stop signals (``retargeting.pipeline._worker_init`` has run)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            status = dict(line.split(":", 1) for line in f if ":" in line)
    except OSError:
        return False
    stops = sum(1 << (s - 1) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP))
    return bool(int(status["SigIgn"], 16) & (1 << (signal.SIGINT - 1))) and not int(status["SigBlk"], 16) & stops


def _wait_until(condition, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
@pytest.mark.parametrize("sig, group", [(signal.SIGTERM, False), (signal.SIGINT, False), (signal.SIGINT, True),
                                        (signal.SIGTERM, True)],
                         ids=["SIGTERM", "SIGINT", "SIGINT-to-the-group", "SIGTERM-to-the-group"])
def test_a_stopped_run_leaves_no_worker_and_no_temporary_folder(tmp_path, sig, group):
    grasps = tmp_path / "grasps.npy"
    np.save(grasps, np.tile(synthetic_grasps(50, seed=0).points, (400, 1, 1)))  # minutes of IK
    beside = tmp_path / "beside"  # (the run's temporary folder is made here, beside --out)
    beside.mkdir()
    out = beside / "out"
    cmd = [sys.executable, "-m", "dextgen.retarget_cli", "keypoints", str(grasps), "--jobs", "2",
           "--no-plots", "--json", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    workers: list[int] = []
    try:
        def started() -> bool:  # (generous: a loaded machine may take long to import and fork)
            nonlocal workers
            workers = [p for p in _descendants(proc.pid) if _ready_worker(p)]
            return proc.poll() is not None or (len(workers) >= 2 and any(beside.iterdir()))
        assert _wait_until(started, 300) and proc.poll() is None, "the run did not start its two workers"
        everything = _descendants(proc.pid)
        os.killpg(proc.pid, sig) if group else proc.send_signal(sig)
        _, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 128 + sig, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0] == (f"dextgen-retarget: stopped by {signal.Signals(sig).name}; --out {out} is as it was: "
                        f"run the same command again to start over")
    assert _wait_until(lambda: not any(_alive(p) for p in everything), 30), \
        f"processes of the run outlived it: {[p for p in everything if _alive(p)]}"
    assert os.listdir(beside) == [], "the run left files behind"


def test_a_pool_ended_by_an_error_leaves_no_worker_and_no_manager_thread():
    """The pool's manager thread must be gone too: on Python 3.11 one still closing its wake-up
    pipe at interpreter exit made a stopped run print an OSError traceback after its message."""
    from retargeting.pipeline import _worker_pool

    with pytest.raises(RuntimeError, match="stop here"):
        with _worker_pool(2) as ex:
            ex.submit(time.sleep, 30)
            procs = list(ex._processes.values())
            manager = ex._executor_manager_thread
            raise RuntimeError("stop here")
    assert len(procs) == 2 and not any(p.is_alive() for p in procs)
    assert manager is not None and not manager.is_alive()


# --------------------------------------------------------------------------- eigengrasp files and the env


def _shipped(hand: str = "barrett") -> dict:
    return json.loads(default_eigengrasp_file(hand).read_text())


@pytest.mark.parametrize("change, message", [
    ({"format_version": True}, "field 'format_version' is True, expected 1"),
    ({"format_version": 1.0}, "field 'format_version' is 1.0, expected 1"),
    ({"explained_variance_ratio": [0.7, 0.3, -0.1, 0.0]},
     "field 'explained_variance_ratio': entry 2 is -0.1, expected >= 0"),
    ({"explained_variance_ratio": [0.2, 0.5, 0.1, 0.0]},
     "field 'explained_variance_ratio': entry 1 (0.5) is above entry 0 (0.2), expected the components in "
     "decreasing order"),
    ({"explained_variance_ratio": [0.9, 0.3, 0.1, 0.0]}, "field 'explained_variance_ratio' sums to 1.3"),
])
def test_eigengrasp_file_fields_are_checked(tmp_path, change, message):
    path = tmp_path / "e.json"
    path.write_text(json.dumps({**_shipped(), **change}))
    with pytest.raises(EigengraspFileError) as e:
        load_eigengrasps(path)
    assert str(e.value).startswith(f"{path}: ") and message in str(e.value)


def test_a_ratio_the_reader_refuses_is_never_written(tmp_path):
    e = load_eigengrasps(default_eigengrasp_file("barrett"))
    bad = Eigengrasps(e.hand, e.actuators, e.mean, e.components, e.scale, e.explained_variance_ratio[::-1])
    with pytest.raises(EigengraspFileError, match="explained_variance_ratio"):
        bad.save(tmp_path / "e.json")
    assert os.listdir(tmp_path) == []


def test_n_eigengrasps_true_is_not_one():
    from dextgen_ctrl.hand_maps import hand_actuator_map
    from dextgen_ctrl.scene import load_scene

    with pytest.raises(EigengraspFileError, match=r"n_eigengrasps = True, expected an integer in \[1, 4\]"):
        load_eigengrasps(default_eigengrasp_file("barrett"), n_eigengrasps=True)
    model = load_scene("barrett", "sphere")
    for bad in (True, False, 0, 5, 2.0):  # (the env's hand map: bool is an int to Python)
        with pytest.raises(EigengraspFileError, match=rf"n_eigengrasps = {bad!r}, expected an integer in \[1, 4\]"):
            hand_actuator_map(model, "barrett", None, bad)
    assert hand_actuator_map(model, "barrett", None, 2).eigengrasps.components.shape[0] == 2


# --------------------------------------------------------------------------- errors name what the user gave


def test_joints_of_a_folder_without_format_says_so(tmp_path, capsys):
    folder = tmp_path / "fits"
    folder.mkdir()
    (folder / "sh_joints.json").write_text("{}")
    assert main(["joints", str(folder), "--hand", "shadow", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"dextgen-retarget: error: {folder}: is a folder; --format npz (the default) reads an .npz "
                   f"file, --format sh_eigen a folder of the authors' ShadowHand fits (sh_joints.json, "
                   f"joint_verification.json): pass --format sh_eigen")
    assert sorted(os.listdir(tmp_path)) == ["fits"]


def test_keypoints_of_a_folder_says_so(tmp_path, capsys):
    assert main(["keypoints", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert f"{tmp_path}: is a folder, expected an .npy/.npz file" in capsys.readouterr().err


def test_a_keypoint_array_of_the_wrong_shape_is_reported_as_given(tmp_path, capsys):
    np.save(tmp_path / "k.npy", np.zeros((6, 63)))
    assert main(["keypoints", str(tmp_path / "k.npy"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "keypoints have shape (6, 63), expected (N, 21, 3) or (21, 3)" in err, err


class _FullDisk:
    """A binary file whose writes fail as on a full disk (ENOSPC)."""

    def __init__(self, f):
        self._f = f

    def write(self, _data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._f.close()


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
@pytest.mark.parametrize("nth, name", [(1, "retargeted.npz"), (2, "eigengrasps.json")])
def test_a_full_disk_names_the_file(tmp_path, capsys, monkeypatch, nth, name):
    np.save(tmp_path / "k.npy", synthetic_grasps(6, seed=0).points)
    out = tmp_path / "o"
    real, opened = os.fdopen, []

    def fdopen(fd, mode="r", *a, **k):  # the nth file written beside --out fills the disk
        f = real(fd, mode, *a, **k)
        if "w" in mode and os.readlink(f"/proc/self/fd/{fd}").startswith(str(tmp_path)):
            opened.append(f)
            if len(opened) == nth:
                return _FullDisk(f)
        return f

    monkeypatch.setattr(os, "fdopen", fdopen)
    assert main(["keypoints", str(tmp_path / "k.npy"), "--out", str(out), "--no-plots", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"dextgen-retarget: error: [Errno 28] {out / name}: cannot write it (No space left on device)"
    assert sorted(os.listdir(tmp_path)) == ["k.npy"]  # nothing half-written, no temporary folder


def test_an_error_names_the_users_folder_not_the_temporary_one(tmp_path, capsys, monkeypatch):
    out = tmp_path / "o"

    def fail(args, *a, **k):
        raise OSError(errno.EACCES, "Permission denied", os.path.join(args.out, "retargeted.npz"))

    monkeypatch.setattr(cli, "_write_outputs", fail)
    assert main(["designed", "--hand", "barrett", "--out", str(out), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert f"'{out / 'retargeted.npz'}'" in err and ".o.tmp-" not in err, err


def test_a_signal_while_the_outputs_are_moved_in_waits_for_all_of_them(tmp_path, capsys, monkeypatch):
    out = tmp_path / "o"
    publish = cli._publish

    def publish_and_be_stopped(staging, final, force):
        os.kill(os.getpid(), signal.SIGTERM)  # (handled in this thread: Stopped is raised once the move is done)
        publish(staging, final, force)

    monkeypatch.setattr(cli, "_publish", publish_and_be_stopped)
    before = signal.getsignal(signal.SIGTERM)
    assert main(["designed", "--hand", "barrett", "--out", str(out), "--no-plots", "--json"]) == 128 + signal.SIGTERM
    err = capsys.readouterr().err.strip()
    assert err == f"dextgen-retarget: stopped by SIGTERM after writing its outputs to --out {out}"
    assert sorted(os.listdir(tmp_path)) == ["o"] and sorted(os.listdir(out)) == ["eigengrasps.json"]
    load_eigengrasps(out / "eigengrasps.json")  # whole
    assert signal.getsignal(signal.SIGTERM) is before  # the handlers are given back


def test_a_signal_before_the_move_leaves_the_folder_as_it_was(tmp_path, capsys, monkeypatch):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    write = cli._write_outputs

    def write_and_be_stopped(*a, **k):
        info = write(*a, **k)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)  # (the handler raises here)
        return info

    monkeypatch.setattr(cli, "_write_outputs", write_and_be_stopped)
    before = signal.getsignal(signal.SIGINT)
    assert main(["designed", "--hand", "barrett", "--out", str(out), "--no-plots"]) == 128 + signal.SIGINT
    assert capsys.readouterr().err.strip() == (f"dextgen-retarget: stopped by SIGINT; --out {out} is as it was: "
                                               f"run the same command again to start over")
    assert sorted(os.listdir(tmp_path)) == ["o"] and sorted(os.listdir(out)) == ["keep.txt"]
    assert signal.getsignal(signal.SIGINT) is before


# --------------------------------------------------------------------------- the files it writes


def test_a_failed_write_keeps_the_old_file_whole(tmp_path):
    from retargeting.files import atomic_write

    target = tmp_path / "retargeted.npz"
    target.write_bytes(b"old")

    def half_then_full_disk(f):
        f.write(b"new, half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OSError, match=rf"^\[Errno 28\] {target}: cannot write it \(No space left on device\)$"):
        atomic_write(str(target), half_then_full_disk)
    assert target.read_bytes() == b"old" and os.listdir(tmp_path) == ["retargeted.npz"]


def test_an_eigengrasp_file_that_fails_to_save_keeps_the_old_one(tmp_path, monkeypatch):
    import dextgen_common.files as files

    e = load_eigengrasps(default_eigengrasp_file("barrett"))
    path = tmp_path / "e.json"
    e.save(path)
    old = path.read_bytes()
    real = os.fdopen

    def fdopen(fd, mode="r", *a, **k):
        return _FullDisk(real(fd, mode, *a, **k))

    monkeypatch.setattr(files.os, "fdopen", fdopen)
    with pytest.raises(OSError, match=rf"^\[Errno 28\] {path}: cannot write it"):
        e.truncated(2).save(path)
    assert path.read_bytes() == old and os.listdir(tmp_path) == ["e.json"]


def test_written_files_get_the_umask_mode(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert main(["designed", "--hand", "barrett", "--out", str(tmp_path / "o"), "--json"]) == 0
    finally:
        os.umask(old)
    capsys.readouterr()
    modes = {n: os.stat(tmp_path / "o" / n).st_mode & 0o777 for n in os.listdir(tmp_path / "o")}
    assert "eigengrasps.json" in modes and "variance.png" in modes
    assert set(modes.values()) == {0o644}, modes
    assert os.stat(tmp_path / "o").st_mode & 0o777 == 0o755


def test_out_keeps_the_users_files_and_mode_on_a_failed_and_a_successful_run(tmp_path, capsys, monkeypatch):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    os.chmod(out, 0o755)
    old = os.umask(0o022)
    try:
        write = cli._write_outputs

        def write_then_fail(*a, **k):
            write(*a, **k)
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(cli, "_write_outputs", write_then_fail)
        assert main(["designed", "--hand", "barrett", "--out", str(out)]) == 2
        assert sorted(os.listdir(out)) == ["keep.txt"] and os.stat(out).st_mode & 0o777 == 0o755
        monkeypatch.setattr(cli, "_write_outputs", write)
        assert main(["designed", "--hand", "barrett", "--out", str(out)]) == 0
    finally:
        os.umask(old)
    capsys.readouterr()
    assert (out / "keep.txt").read_text() == "mine" and os.stat(out).st_mode & 0o777 == 0o755
    modes = {n: os.stat(out / n).st_mode & 0o777 for n in os.listdir(out) if n != "keep.txt"}
    assert {"eigengrasps.json", "variance.png"} <= set(modes) and set(modes.values()) == {0o644}, modes
    assert sorted(os.listdir(tmp_path)) == ["o"]
