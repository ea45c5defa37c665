"""dextgen-retarget's output folder: written beside, then moved in file by file; nothing of the
user's is lost, on a failure or a success."""

import json
import os

import numpy as np

from dextgen import retarget_cli as cli
from dextgen.retarget_cli import main


def _old_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "eigengrasps.json").write_text('{"old": true}')
    (out / "stale.png").write_bytes(b"old plot")
    return out


def _snapshot(folder):
    return {p: (folder / p).read_bytes() for p in sorted(os.listdir(folder))}


def test_failed_run_leaves_the_folder_as_it_was(tmp_path, capsys, monkeypatch):
    out = _old_folder(tmp_path)
    before = _snapshot(out)
    constant = tmp_path / "constant.npz"
    np.savez(constant, commands=np.full((10, 4), 0.2))
    assert main(["joints", str(constant), "--hand", "barrett", "--out", str(out), "--no-plots"]) == 2
    assert "same command" in capsys.readouterr().err
    assert _snapshot(out) == before
    # a run that fails half-way through its writing (here: after the eigengrasp file)
    real = cli._write_outputs

    def fail_after_writing(args, *a, **k):
        real(args, *a, **k)
        raise RuntimeError("disk full")

    monkeypatch.setattr(cli, "_write_outputs", fail_after_writing)
    assert main(["designed", "--hand", "barrett", "--out", str(out), "--no-plots"]) == 2
    assert "disk full" in capsys.readouterr().err
    assert _snapshot(out) == before
    assert sorted(os.listdir(tmp_path)) == ["constant.npz", "out"]  # no temporary folder left


def test_successful_run_keeps_the_users_files_and_the_folder_mode(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    os.chmod(out, 0o755)
    (out / "keep.txt").write_text("mine")
    old = os.umask(0o022)
    try:
        assert main(["designed", "--hand", "barrett", "--out", str(out), "--json", "--no-plots"]) == 0
    finally:
        os.umask(old)
    s = json.loads(capsys.readouterr().out)
    assert sorted(os.listdir(out)) == ["eigengrasps.json", "keep.txt"]
    assert (out / "keep.txt").read_text() == "mine"
    assert os.stat(out).st_mode & 0o777 == 0o755
    assert os.stat(out / "eigengrasps.json").st_mode & 0o777 == 0o644  # not mkstemp's 0600
    assert s["eigengrasps"] == str(out / "eigengrasps.json")
    assert json.loads((out / "eigengrasps.json").read_text())["hand"] == "barrett"
    assert sorted(os.listdir(tmp_path)) == ["out"]  # no temporary folder left
    # a new folder (and its parents) is made
    new = tmp_path / "a" / "b"
    assert main(["designed", "--hand", "barrett", "--out", str(new), "--no-plots"]) == 0
    assert (new / "eigengrasps.json").is_file()


def test_the_tools_own_outputs_are_overwritten_only_with_force(tmp_path, capsys):
    out = _old_folder(tmp_path)
    before = _snapshot(out)
    assert main(["designed", "--hand", "barrett", "--out", str(out), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert f"{out / 'eigengrasps.json'} exists" in err and "--force" in err
    assert _snapshot(out) == before
    assert sorted(os.listdir(tmp_path)) == ["out"]
    assert main(["designed", "--hand", "barrett", "--out", str(out), "--no-plots", "--force"]) == 0
    assert json.loads((out / "eigengrasps.json").read_text())["hand"] == "barrett"
    assert (out / "stale.png").read_bytes() == b"old plot"  # not the tool's output this time: kept


def test_out_pointing_at_a_file_is_an_error(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    assert main(["designed", "--hand", "barrett", "--out", str(f), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert f"--out {f}: is a file, expected a folder" in err
    assert f.read_text() == "keep me"
    assert main(["designed", "--hand", "barrett", "--out", str(f / "sub"), "--no-plots"]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["file.txt"]


import pytest  # noqa: E402


@pytest.mark.parametrize("args, message", [
    (["synthetic", "--jobs", "0"], "--jobs: expected an integer >= 1, got 0"),
    (["synthetic", "--jobs", "-1"], "--jobs: expected an integer >= 1, got -1"),
    (["synthetic", "--starts", "0"], "--starts: expected an integer >= 1, got 0"),
    (["synthetic", "--threshold-mm", "nan"], "--threshold-mm: expected a finite distance in mm > 0, got nan"),
    (["synthetic", "--n", "0"], "--n: expected an integer >= 1, got 0"),
    (["joints", "x.npz", "--plot-eigengrasps", "-3"], "--plot-eigengrasps: expected an integer >= 1, got -3"),
])
def test_counts_and_thresholds_out_of_range_are_refused(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as e:
        main([*args, "--hand", "shadow", "--out", str(tmp_path / "o")])
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
