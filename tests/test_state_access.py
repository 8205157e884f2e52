"""One state module: pages and ui modules reach session state only through ui.state.

The in-browser Tune panel (ui/tune_component) included: its component keys are named in ui.state and read and
written through its accessors.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "app.py", *sorted((ROOT / "pages").glob("*.py")), *sorted((ROOT / "ui").rglob("*.py"))]
OWNERS = {ROOT / "ui" / "state.py"}


def session_state_uses(path: Path) -> list[int]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and node.attr == "session_state"
        and isinstance(node.value, ast.Name)
        and node.value.id == "st"
    ]


@pytest.mark.parametrize("path", [p for p in FILES if p not in OWNERS], ids=lambda p: str(p.relative_to(ROOT)))
def test_only_ui_state_touches_session_state(path):
    assert session_state_uses(path) == [], f"{path.relative_to(ROOT)} reads or writes st.session_state; use ui.state"


def test_the_check_finds_a_use():
    assert session_state_uses(ROOT / "ui" / "state.py")
