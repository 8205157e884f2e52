"""Layering: willans_core is pure numpy and never imports the UI stack (HOUSE_STYLE.md).

Imports point one way: app.py, pages/ -> ui/ -> willans_core. The core must not
import streamlit or plotly, nor the layers above it. ruff's banned-api rule
(pyproject.toml) says the same; this test holds wherever pytest runs.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
CORE_DIR = REPO_ROOT / "willans_core"
#: Top-level modules willans_core must never import: the UI stack and the layers above the core.
BANNED_IN_CORE = frozenset({"streamlit", "plotly", "ui", "pages", "app"})
#: Calls that import a module named by a string.
_DYNAMIC_IMPORTERS = frozenset({"__import__", "import_module"})


def imported_modules(source: str, filename: str = "<string>") -> list[tuple[int, str]]:
    """Return ``(line, module)`` for each absolute import in ``source``, static or by string."""
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source, filename=filename)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module:
                found.append((node.lineno, node.module))
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else None
            if name in _DYNAMIC_IMPORTERS and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    found.append((node.lineno, arg.value))
    return found


def banned_imports(source: str, filename: str = "<string>") -> list[str]:
    """Describe each import of a module in :data:`BANNED_IN_CORE` found in ``source``."""
    return [
        f"{filename}:{line}: imports {module}"
        for line, module in imported_modules(source, filename)
        if module.split(".")[0] in BANNED_IN_CORE
    ]


def core_files() -> list[Path]:
    return sorted(CORE_DIR.rglob("*.py"))


def test_core_files_are_found():
    # Guards the walk itself: an empty list would make the layering test pass vacuously.
    names = {path.name for path in core_files()}
    assert {"__init__.py", "cycles.py", "units.py"} <= names


@pytest.mark.parametrize("path", core_files(), ids=lambda p: p.relative_to(REPO_ROOT).as_posix())
def test_core_module_does_not_import_ui_stack(path: Path):
    source = path.read_text(encoding="utf-8")
    assert banned_imports(source, path.relative_to(REPO_ROOT).as_posix()) == []


@pytest.mark.parametrize(
    "source",
    [
        "import streamlit",
        "import streamlit as st",
        "import plotly.graph_objects as go",
        "from plotly import express",
        "from streamlit.testing.v1 import AppTest",
        "def f():\n    import plotly.io",
        "try:\n    import streamlit\nexcept ImportError:\n    pass",
        "import importlib\nimportlib.import_module('streamlit')",
        "__import__('plotly.express')",
        "from ui import state",
    ],
)
def test_checker_catches_banned_import(source: str):
    assert len(banned_imports(source)) == 1


@pytest.mark.parametrize(
    "source",
    [
        "import numpy as np",
        "from . import units",
        "from .cycles import load_cycle",
        "import streamlined_helpers",
        "import plotlyish",
        "text = 'import streamlit'",
    ],
)
def test_checker_allows_other_imports(source: str):
    assert banned_imports(source) == []
