"""Each script of ``examples/`` runs as a user runs it (a subprocess, from another directory) and
prints a result that holds: the grasp succeeds, the policy reaches its goals, the retargeting
residual is small."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).parents[1] / "examples"


def _check_scripted_grasp(out: str) -> None:
    phases = re.findall(r"^step +\d+: (\w+)", out, re.M)
    assert phases[:3] == ["pregrasp", "descend", "close"] and "lift" in phases, phases
    line = re.search(r"^object ([\d.]+) cm from the goal \((\w+)\)$", out, re.M)
    assert line and line[2] == "success" and float(line[1]) < 5.0, out
    stats = json.loads(out[out.index("\n{") + 1:])
    assert stats["episodes"] == 2 and stats["success_rate"] >= 0.5, stats


def _check_real_arm_loop(out: str) -> None:
    result = json.loads(out.strip().splitlines()[-1])
    assert result["episodes"] == 5 and result["success_rate"] >= 0.8, result
    assert result["final_distance_m_median"] < 0.05, result


def _check_retarget_synthetic(out: str) -> None:
    kept = re.search(r"^kept (\d+) of (\d+)", out, re.M)
    assert kept and int(kept[2]) == 100 and int(kept[1]) >= 90, out
    residual = re.search(r"median keypoint residual ([\d.]+) mm", out)
    assert residual and float(residual[1]) < 5.0, out
    variance = re.search(r"1\.\.5 eigengrasps: \[([^\]]*)\]", out)
    cumulative = np.array(variance[1].split(), dtype=float)
    assert cumulative.shape == (5,) and np.all(np.diff(cumulative) > 0) and 0 < cumulative[-1] <= 1, out
    command = re.search(r"weight \+1: \[([^\]]*)\]", out, re.S)
    assert len(command[1].split()) == 20, out  # the ShadowHand's 20 actuators


#: example -> (arguments that keep it short, the check of what it prints)
CASES = {
    "scripted_grasp.py": (["--episodes", "2", "--seed", "0"], _check_scripted_grasp),
    "real_arm_loop.py": (["--episodes", "5", "--seed", "0", "--json"], _check_real_arm_loop),
    "retarget_synthetic.py": ([], _check_retarget_synthetic),
}


def test_every_example_has_a_case():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_example_runs(name, tmp_path):
    args, check = CASES[name]
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    check(proc.stdout)
