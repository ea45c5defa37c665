"""`dextgen` commands of dextgen/cli.py: bad input gives one clear line and exit status 2, no traceback."""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import re

import gymnasium as gym
import pytest

from dextgen.cli import main
from dextgen_ctrl.envs import ENV_IDS, check_env_request


@pytest.mark.parametrize("argv, pattern", [
    (["scripted", "--env", "DextGen/Nope-v1", "--episodes", "1"],
     r"dextgen scripted: error: unknown env id 'DextGen/Nope-v1'.*The DextGen ids are: DextGen/ParallelJawCube-v2"),
    (["scripted", "--env", "DextGen/ParallelJawCube-v0", "--episodes", "1"], r"Did you mean DextGen/ParallelJawCube-v2"),
    (["scripted", "--env", "DextGen/ParallelJawCube-v2", "--env-kwargs", '{"bogus": 1}', "--episodes", "1"],
     r"unknown keyword argument\(s\) \['bogus'\]; expected some of \['orientation_repr'"),
    (["scripted", "--env", "DextGen/ParallelJawCube-v2", "--env-kwargs", "{bad", "--episodes", "1"],
     r"--env-kwargs: not valid JSON"),
    (["scripted", "--env", "DextGen/ParallelJawCube-v2", "--env-kwargs", "[1]", "--episodes", "1"],
     r"--env-kwargs: expected a JSON object"),
    (["scripted", "--env", "DextGen/BarrettCube-v2", "--env-kwargs", '{"orientation_repr": "quaternion"}', "--episodes", "1"],
     r"orientation_repr: expected .*'6d'.*'euler'.*got 'quaternion'"),
    (["scripted", "--env", "DextGen/ShadowReach-v2", "--env-kwargs", '{"n_eigengrasps": 2}', "--episodes", "1"],
     r"ShadowReach-v2: a Reach task has no hand command: n_eigengrasps"),
    (["scripted", "--env", "DextGen/BarrettCube-v2", "--env-kwargs", '{"eigengrasps": "/nonexistent.json"}',
      "--episodes", "1"], r"/nonexistent.json: no such eigengrasp file"),
    (["render", "--env", "DextGen/Nope-v1", "--scripted", "--out", "x.mp4"], r"dextgen render: error: unknown env id"),
    (["render", "--env", "DextGen/ParallelJawCube-v2", "--scripted", "--out", "x.mp4", "--env-kwargs", "{bad"],
     r"dextgen render: error: --env-kwargs: not valid JSON"),
    (["bench", "env", "--env", "Nope-v0", "--steps", "10"], r"dextgen bench: error: unknown env id 'Nope-v0'"),
    (["scripted", "--hand", "barrett", "--episodes", "1"], r"give --env ID, or both --hand and --object"),
    (["train", "--set", "hidden=[1,", "--out", "x.mp4"], r"--set 'hidden=\[1,': the value is not valid YAML at column 4"),
    (["train", "--env", "DextGen/BarrettSphere-v2", "--set", "train_env_kwargs={start_grasped: 2}", "--out", "x.mp4"],
     r"field 'train_env_kwargs' \{\"start_grasped\": 2\}.*start_grasped: expected a probability"),
    (["demos", "--env", "DextGen/ShadowSphere-v2", "--env-kwargs", '{"n_eigengrasps": 5}', "--episodes", "1",
          "--out", "x.mp4"], r"dextgen demos: error: EnvPickPolicy on the shadow hand and the sphere: the scripted "
                             r"eigengrasp grasp's weights are of .*n_eigengrasps=7; this env's hand acts through "
                             r".*n_eigengrasps=5"),
])
def test_clear_errors(argv: list[str], pattern: str, capsys: pytest.CaptureFixture, tmp_path) -> None:
    argv = [str(tmp_path / a) if a == "x.mp4" else a for a in argv]
    assert main(argv) == 2
    assert not (tmp_path / "x.mp4").exists()  # nothing written
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert re.search(pattern, err), err


def test_check_env_request() -> None:
    for env_id in ENV_IDS:
        check_env_request(env_id, {"orientation_repr": "euler"})
    with pytest.raises(ValueError, match="unknown env id"):
        check_env_request("DextGen/Foo-v1")


@pytest.mark.parametrize("kwargs", [{"n_eigengrasps": 2}, {"eigengrasps": "robots/eigengrasps/barrett.json"},
                                    {"eigengrasps": "robots/eigengrasps/barrett.json", "n_eigengrasps": 2}])
def test_reach_envs_refuse_eigengrasps(kwargs: dict) -> None:
    with pytest.raises(ValueError, match=r"BarrettReach-v2: a Reach task has no hand command"):
        gym.make("DextGen/BarrettReach-v2", **kwargs)


def test_measuring_commands_print_json_without_nan(monkeypatch, capsys) -> None:
    """A benchmark whose figure is NaN (here: physics timed as NaN) prints ``null``, valid JSON."""
    import json

    import benchmarks.physics

    def nan_bench(hand, obj, steps=20000, seed=0):
        return {"hand": hand, "steps_per_s": float("nan"), "mean_us": float("inf")}

    monkeypatch.setattr(benchmarks.physics, "bench_physics", nan_bench)
    assert main(["bench", "physics", "--hand", "parallel_jaw", "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in JSON")) == {
        "hand": "parallel_jaw", "steps_per_s": None, "mean_us": None}


def test_train_out_at_a_file_and_eval_of_a_worker_file_say_so(tmp_path, capsys) -> None:
    from policies import cli
    from policies.checkpoint import atomic_torch_save

    f = tmp_path / "afile"
    f.write_text("keep")
    for out in (f, f / "sub"):
        assert cli.train_main(["--env", "policies.toy_env:PointGoal-v0", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and "Errno" not in err and f"--out {out}:" in err, err
    assert f.read_text() == "keep"
    worker = tmp_path / "worker_0.e1.pt"
    atomic_torch_save({"replay": __import__("numpy").zeros(3), "epoch": 1}, worker, "worker")  # as a run's
    assert cli.eval_main(["--policy", str(worker)]) == 2
    err = capsys.readouterr().err
    assert "not a policy file" in err and "weights_only" not in err, err
