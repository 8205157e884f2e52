"""The README's and docs/REAL_WORLD.md's real-world figures are what scripts/real_world_figures.py makes today."""

from __future__ import annotations

import importlib.util
import sys

from support import REPO_ROOT


def test_real_world_figures_are_up_to_date():
    spec = importlib.util.spec_from_file_location("real_world_figures", REPO_ROOT / "scripts" / "real_world_figures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    assert module.main(["--check"]) == 0, "run python scripts/real_world_figures.py"
