"""Helpers several test modules share: the CLI run in-process, a build tool loaded as a module, a CSV read."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path
from types import ModuleType

from willans_core.cli import main

REPO_ROOT = Path(__file__).resolve().parents[1]


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    """Run ``python -m willans_core`` in this process; returns (exit status, stdout, stderr)."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def run_cli_json(capsys, *argv):
    """The CLI with ``--json``: it must succeed, print nothing on stderr, and its output is returned parsed."""
    status, out, err = run_cli(capsys, *argv, "--json")
    assert status == 0, err
    assert err == ""
    return json.loads(out)


def load_tool(name: str) -> ModuleType:
    """``tools/<name>.py`` (a build script, not a package module) imported as a module."""
    spec = importlib.util.spec_from_file_location(name, REPO_ROOT / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))
