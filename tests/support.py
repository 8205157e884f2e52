"""Helpers several test modules share: the CLI run in-process, a build tool loaded as a module, a CSV read."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path
from types import ModuleType

from streamlit.testing.v1 import AppTest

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


def run_page(script: str, query: dict | None = None, timeout: float = 120) -> AppTest:
    """A page run in Streamlit's AppTest with the link ``query``; it must run without an exception."""
    at = AppTest.from_file(script, default_timeout=timeout)
    for key, value in (query or {}).items():
        at.query_params[key] = value
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    return at
