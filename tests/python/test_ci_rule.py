"""tests/conftest.py: under CI a skip is a failure (libcanard's rule: all tests are mandatory)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]

SAMPLE = '''
import pytest

def test_skips():
    pytest.skip("not here")

@pytest.mark.skipif(True, reason="condition")
def test_skipif():
    pass

@pytest.mark.xfail(reason="known", strict=True)
def test_xfail():
    assert 0

def test_passes():
    pass
'''


def _run(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess[str]:
    (tmp_path / "tests" / "sub").mkdir(parents=True, exist_ok=True)
    shutil.copy(TESTS / "conftest.py", tmp_path / "tests" / "conftest.py")
    (tmp_path / "tests" / "sub" / "test_sample.py").write_text(SAMPLE)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # the rule lives in conftest.py; plugins only cost start-up time
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rA", "-p", "no:cacheprovider", "tests/sub"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


def test_skips_fail_under_ci_and_only_there(tmp_path: Path) -> None:
    local = _run(tmp_path, None)
    assert local.returncode == 0 and "2 skipped" in local.stdout, local.stdout
    for value in ("true", "1"):
        ci = _run(tmp_path, value)
        assert ci.returncode == 1, ci.stdout
        assert "FAILED tests/sub/test_sample.py::test_skips" in ci.stdout
        assert "ERROR tests/sub/test_sample.py::test_skipif" in ci.stdout  # a skipif skips in setup
        assert "skipped under CI" in ci.stdout and "1 xfailed" in ci.stdout and "1 passed" in ci.stdout
    off = _run(tmp_path, "false")
    assert off.returncode == 0 and "2 skipped" in off.stdout
