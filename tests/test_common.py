"""The leaf utilities: atomic writes keep the old file on failure and the usual mode, the
process-alive check sees zombies as ended, JSON flags name the flag."""

import errno
import os
import stat
import subprocess
import sys

import pytest

from dextgen_common import atomic_path, atomic_write, atomic_write_text, json_dict, pid_alive, process_state


def _mode(path):
    return stat.S_IMODE(path.stat().st_mode)


def test_atomic_write_gives_the_umask_mode_and_replaces_whole(tmp_path):
    old = os.umask(0o022)
    try:
        target = tmp_path / "a.txt"
        atomic_write_text(target, "one")
        atomic_write_text(target, "two")
    finally:
        os.umask(old)
    assert target.read_text() == "two"
    assert _mode(target) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def fail(f):
        f.write(b"half")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        atomic_write(target, fail)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin"]


def test_a_full_disk_error_names_the_file(tmp_path):
    def full(f):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError) as e:
        atomic_write(tmp_path / "big.npz", full)
    assert e.value.errno == errno.ENOSPC and "big.npz" in str(e.value)
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_renames_on_success_and_cleans_on_failure(tmp_path):
    target = tmp_path / "clip.mp4"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".mp4" and tmp.parent == tmp_path
        tmp.write_bytes(b"frames")
    assert target.read_bytes() == b"frames"
    with pytest.raises(ValueError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"broken")
            raise ValueError("encoder failed")
    assert target.read_bytes() == b"frames"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]


def test_pid_alive_sees_a_zombie_and_a_reaped_child_as_ended():
    assert pid_alive(os.getpid())
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    while process_state(child.pid) not in ("Z", None):  # ended, not yet reaped: a zombie
        pass
    assert not pid_alive(child.pid)
    child.wait()
    assert not pid_alive(child.pid) and not pid_alive(0) and not pid_alive(-5)


@pytest.mark.parametrize("text, error", [("{bad", "not valid JSON"), ("[1, 2]", "expected a JSON object")])
def test_json_dict_names_the_flag(text, error):
    with pytest.raises(ValueError, match=f"--env-kwargs: {error}"):
        json_dict(text, "--env-kwargs")
    assert json_dict('{"n": 7}', "--x") == {"n": 7} and json_dict(None, "--x") == {} and json_dict(" ", "--x") == {}
