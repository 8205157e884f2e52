"""After ``import willans_core`` alone, every submodule a user reaches for is there (no second import)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_core_submodules_are_reachable_from_the_package():
    code = (
        "import willans_core as w; "
        "print(w.label.vehicle_label.__name__, w.whatif.tornado.__name__, w.cold.cold_fit.__name__, "
        "w.sensitivity.sweep.__name__)"
    )
    # A fresh interpreter: in this one another test may have imported the submodules already.
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["vehicle_label", "tornado", "cold_fit", "sweep"]
