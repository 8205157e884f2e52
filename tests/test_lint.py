"""The code stays ruff-clean (lint and format), with the settings in pyproject.toml."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff(*args: str) -> subprocess.CompletedProcess:
    ruff = shutil.which("ruff")
    cmd = [ruff, *args] if ruff else [sys.executable, "-m", "ruff", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args", [("check", "."), ("format", "--check", ".")], ids=["check", "format"])
def test_ruff_is_clean(args):
    result = _ruff(*args)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_library_is_held_to_numpydoc_docstrings():
    """ruff's pydocstyle rules, numpy convention, on willans_core: every public function, class and method has a
    docstring, and every parameter of a documented function is described (D417). The explicit check, run on the
    library alone, also holds if pyproject.toml's selection is ever narrowed."""
    result = _ruff(
        "check",
        "--select",
        "D,D417",
        "--ignore",
        "D401,D105",
        "--config",
        "lint.pydocstyle.convention='numpy'",
        "--config",
        "lint.per-file-ignores={'willans_core/cli.py' = ['D103']}",
        "willans_core",
    )
    assert result.returncode == 0, result.stdout + result.stderr
