"""Under CI a test may skip only for what the machine lacks; any other skip fails the run."""

import os
import shutil
import subprocess
import sys
from pathlib import Path


def _run(tmp_path: Path, ci: bool) -> str:
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    (tmp_path / "test_x.py").write_text(
        "import pytest\n\n"
        "def test_broken():\n    pytest.skip('something failed to load')\n\n"
        "def test_machine():\n    pytest.skip('no libEGL on this machine')\n")
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci:
        env["CI"] = "true"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:xdist", "-p", "no:cacheprovider",
                           str(tmp_path)], capture_output=True, text=True, env=env, cwd=tmp_path)
    return proc.stdout.strip().splitlines()[-1]


def test_an_unexpected_skip_fails_under_ci(tmp_path):
    last = _run(tmp_path, ci=True)
    assert "1 failed" in last and "1 skipped" in last, last


def test_outside_ci_both_skip(tmp_path):
    assert "2 skipped" in _run(tmp_path, ci=False)
