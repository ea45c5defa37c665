"""The write-ups' numbers agree with the committed run files (docs/results/recompute.py), and every
committed run's config.yaml says what made it (made_by)."""
from __future__ import annotations

import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "docs" / "results" / "recompute.py"


def _recompute():
    spec = importlib.util.spec_from_file_location("recompute", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["recompute"] = mod  # dataclasses look their module up by name
    spec.loader.exec_module(mod)
    return mod


rc = _recompute()


def _copy(tmp_path: Path) -> Path:
    """The docs and the run files the checks read (not the policies), in a temporary tree."""
    root = tmp_path / "repo"
    (root / "docs").mkdir(parents=True)
    shutil.copy(REPO / "README.md", root / "README.md")
    shutil.copytree(REPO / "docs" / "results", root / "docs" / "results",
                    ignore=shutil.ignore_patterns("*.pt", "*.png", "*.npz", "*.mp4"))
    return root


def test_docs_agree_with_the_files():
    checks = rc.run_checks(REPO)
    bad = [c.line() for c in checks if not c.ok]
    assert not bad, "doc numbers that disagree with their files:\n" + "\n".join(bad)
    per_doc = {d: sum(c.doc == d for c in checks) for d in (rc.PAPER, rc.README, rc.EXPLORATION, rc.TIME, rc.RESULTS)}
    # the coverage the issue asks for: paper.md's tables and the README's results section
    assert per_doc[rc.PAPER] >= 400 and per_doc[rc.README] >= 60, per_doc
    assert per_doc[rc.EXPLORATION] >= 30 and per_doc[rc.TIME] >= 30 and per_doc[rc.RESULTS] >= 60, per_doc


def test_the_20_joint_arm_at_1_2m():
    """The earlier slip: paper.md gave 0.006 at 1.2M where the run's metrics.csv has 0.0125."""
    rows = rc._metrics(REPO, "experiments/eigengrasps_reduced/full_joints_s0")
    assert rc.row_at(rows, 1.2e6)["success_rate"] == pytest.approx(0.0125)
    assert "| 1.2M | 0.281 | 0.0125 |" in (REPO / rc.PAPER).read_text()


def test_a_wrong_number_in_a_table_is_caught(tmp_path, capsys):
    root = _copy(tmp_path)
    paper = root / rc.PAPER
    text = paper.read_text()
    assert text.count("| 1.2M | 0.281 | 0.0125 |") == 1
    paper.write_text(text.replace("| 1.2M | 0.281 | 0.0125 |", "| 1.2M | 0.281 | 0.006 |"))
    assert rc.main(["--root", str(root)]) == 1
    err = capsys.readouterr().err
    bad = [line for line in err.splitlines() if "MISMATCH" in line]
    assert len(bad) == 1 and "'20 joints' at 1.2M" in bad[0] and "doc '0.006'" in bad[0], err


def test_a_wrong_number_in_prose_or_a_changed_file_is_caught(tmp_path, capsys):
    root = _copy(tmp_path)
    readme = root / "README.md"
    readme.write_text(readme.read_text().replace("0.985 over 200 eval episodes", "0.99 over 200 eval episodes"))
    metrics = root / "docs/results/experiments/shadow_mesh_reduced/eigengrasps_7_s0/metrics.csv"
    lines = metrics.read_text().splitlines()
    cols = lines[0].split(",")
    last = lines[-1].split(",")
    last[cols.index("success_rate")] = "0.5"  # the file now says something else than the docs
    metrics.write_text("\n".join(lines[:-1] + [",".join(last)]) + "\n")
    assert rc.main(["--root", str(root), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    bad = [c for c in out["checks"] if not c["ok"]]
    assert out["mismatches"] == len(bad) > 0
    assert any(c["doc"] == rc.README and "not in the doc" in c["error"] and "0.985" in c["where"] for c in bad)
    mesh = [c for c in bad if "shadow_mesh_reduced" in c["what"]]
    assert any(c["doc"] == rc.PAPER and c["doc_text"] == "0.181" and c["value"] == 0.5 for c in mesh)  # a table
    assert any(c["doc"] == rc.README and c["doc_text"] == "0.18" and c["value"] == 0.5 for c in mesh)  # prose


def test_a_table_without_its_marker_is_caught(tmp_path):
    root = _copy(tmp_path)
    paper = root / rc.PAPER
    text = paper.read_text()
    marker = re.search(r"<!-- recompute: steps in the first column\n\"7 eigengrasps\".*?-->\n", text, re.S)
    paper.write_text(text[: marker.start()] + text[marker.end():])
    bad = [c for c in rc.run_checks(root) if not c.ok]
    assert len(bad) == 1 and "without a <!-- recompute: --> marker" in bad[0].error


def test_numbers_parse_and_round_as_written():
    n = rc.parse_number
    assert n("1.28M").value == 1.28e6 and n("1.28M").tolerance == pytest.approx(5e3)
    assert n("57 %").value == pytest.approx(0.57) and n("480k").value == 480e3
    assert rc.matches(n("0.013"), 0.0125) and rc.matches(n("0.04"), 0.0375) and not rc.matches(n("0.006"), 0.0125)
    assert rc.matches(n("π"), 3.141592653589793) and not rc.matches(n("π"), 2.5132741228718345)


def test_the_script_runs_from_the_command_line():
    out = subprocess.run([sys.executable, str(SCRIPT), "--json"], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert json.loads(out.stdout)["mismatches"] == 0


# ------------------------------------------------------------------- provenance -------

HEX40 = re.compile(r"^[0-9a-f]{40}(\+dirty)?$")
RUN_CONFIGS = sorted((REPO / "docs" / "results").rglob("config.yaml"))


@pytest.mark.parametrize("path", RUN_CONFIGS, ids=lambda p: str(p.relative_to(REPO / "docs" / "results").parent))
def test_every_committed_run_says_what_made_it(path):
    data = yaml.safe_load(path.read_text())
    made_by = data.get("made_by")
    assert isinstance(made_by, list) and made_by, f"{path}: no made_by"
    for seg in made_by:
        missing = {"cpu_model", "precision", "commit"} - set(seg)
        assert not missing, f"{path}: made_by entry without {sorted(missing)}"
        if "added_in_commit" in seg:  # filled in afterwards, from git history
            assert HEX40.match(seg["added_in_commit"]) and seg["recorded_afterwards"]
            assert all(HEX40.match(c) for c in seg["metrics_changed_in"])
        else:  # written by the trainer
            assert seg["started_utc"] and isinstance(seg["workers"], int)
            assert seg["commit"] is None or HEX40.match(seg["commit"]), seg["commit"]  # None: no git checkout


@pytest.mark.parametrize("path", RUN_CONFIGS, ids=lambda p: str(p.relative_to(REPO / "docs" / "results").parent))
def test_a_committed_run_config_still_loads(path):
    """made_by is a record, not a setting: --config RUN/config.yaml and --resume read past it."""
    try:
        from policies.config import load_config
    except ImportError:  # before the config module was split from the trainer
        from policies.train import load_config

    cfg = load_config(path)
    assert cfg.to_dict()["env_id"] == yaml.safe_load(path.read_text())["env_id"]
