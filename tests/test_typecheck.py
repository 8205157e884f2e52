"""``mypy`` passes on willans_core with the settings in pyproject.toml ([tool.mypy]).

The cache goes to ``tmp_path``, so the check starts cold (as in CI) and writes nothing into the tree.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_passes_on_the_library(tmp_path):
    cmd = [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy-cache")]
    result = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    # mypy is in requirements-dev.txt; its absence is a failure, not a skip.
    assert "No module named mypy" not in result.stderr, result.stderr
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Success: no issues found" in result.stdout, result.stdout
