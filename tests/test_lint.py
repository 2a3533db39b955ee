"""Linters run as tests (configured in pyproject.toml): ruff like ament_flake8 (99 columns),
and mypy on the core (pe_ros/core)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists() and shutil.which("ruff") is None:
        pytest.fail("ruff is not installed (requirements/dev.txt)")
    out = subprocess.run([ruff, "check", "pe_ros", "tests", "tools", "benchmarks"],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.slow
def test_mypy_core_is_clean() -> None:
    # the mypy of this interpreter first: it must see the same numpy and numba stubs
    mypy = str(Path(sys.executable).with_name("mypy"))
    if not Path(mypy).exists():
        mypy = shutil.which("mypy") or ""
    if not mypy:
        pytest.fail("mypy is not installed (requirements/dev.txt)")
    # files and options come from [tool.mypy] in pyproject.toml (read from the repo root)
    out = subprocess.run([mypy], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
