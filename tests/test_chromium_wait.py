"""The background install of Chromium that scripts/setup_test.sh starts on a fresh machine, as the tests meet it.

The tests in ``conftest.RUN_BEFORE_CHROMIUM`` run while apt-get installs Chromium; every other test first waits for
the file that receives apt-get's exit code. These tests check that wait on prepared files (no install is run), and
that no module on the list uses Chromium's users by name: a browser, kaleido, the image renderer, AppTest or a
running app.
"""

from __future__ import annotations

import ast
import threading
from pathlib import Path

import browser_support
import conftest
import pytest

TESTS = Path(__file__).resolve().parent


def test_the_wait_returns_without_a_background_install(monkeypatch):
    monkeypatch.delenv(browser_support.CHROMIUM_INSTALL_ENV, raising=False)
    assert not browser_support.chromium_install_pending()
    browser_support.wait_for_chromium_install()


def test_the_wait_ends_when_apt_writes_success(monkeypatch, tmp_path):
    status = tmp_path / "apt-status"
    monkeypatch.setenv(browser_support.CHROMIUM_INSTALL_ENV, str(status))
    assert browser_support.chromium_install_pending()

    def apt_ends():  # as setup_test.sh writes it: the whole file appears at once
        (tmp_path / "apt-status.tmp").write_text("0\n")
        (tmp_path / "apt-status.tmp").replace(status)

    writer = threading.Thread(target=apt_ends)
    writer.start()  # the install ends while the test waits (or before: the wait must end either way)
    browser_support.wait_for_chromium_install()
    writer.join()
    assert not browser_support.chromium_install_pending()


def test_a_failed_install_fails_the_waiting_test_with_apts_log(monkeypatch, tmp_path):
    status = tmp_path / "apt-status"
    status.write_text("100\n")
    (tmp_path / "apt-status.log").write_text("E: Unable to locate package chromium\n")
    monkeypatch.setenv(browser_support.CHROMIUM_INSTALL_ENV, str(status))
    with pytest.raises(RuntimeError, match=r"exit code 100\):\nE: Unable to locate package chromium"):
        browser_support.wait_for_chromium_install()


def test_an_install_that_never_ends_is_reported_at_the_deadline(monkeypatch, tmp_path):
    monkeypatch.setenv(browser_support.CHROMIUM_INSTALL_ENV, str(tmp_path / "apt-status"))
    monkeypatch.setattr(browser_support, "CHROMIUM_INSTALL_WAIT_S", 0.0)
    with pytest.raises(RuntimeError, match="has not installed chromium within 0 s"):
        browser_support.wait_for_chromium_install()


#: Names that start or need Chromium in a test module.
CHROMIUM_USERS = {"browser_support", "kaleido", "playwright", "renderer", "AppTest", "running_app", "chromium_browser"}


def _names_used(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {part for alias in node.names for part in alias.name.split(".")}
        elif isinstance(node, ast.ImportFrom):
            names |= set((node.module or "").split(".")) | {alias.name for alias in node.names}
        elif isinstance(node, ast.Name):
            names.add(node.id)
        elif isinstance(node, ast.Attribute):
            names.add(node.attr)
        elif isinstance(node, ast.arg) and node.arg in {"browser", "paths"}:  # conftest's fixtures that open Chromium
            names.add(f"fixture {node.arg}")
    return names


#: This module reads browser_support's install wait, and nothing of it that opens a browser.
CHECKED = sorted(conftest.RUN_BEFORE_CHROMIUM - {Path(__file__).stem})


@pytest.mark.parametrize("module", CHECKED)
def test_a_module_that_runs_before_chromium_uses_nothing_that_needs_it(module):
    path = TESTS / f"{module}.py"
    assert path.exists(), f"conftest.RUN_BEFORE_CHROMIUM names {module}, which is not a test module"
    used = _names_used(path) & (CHROMIUM_USERS | {"fixture browser", "fixture paths"})
    assert not used, f"{module} uses {sorted(used)}: take it out of RUN_BEFORE_CHROMIUM"


def test_this_module_runs_before_chromium():
    assert Path(__file__).stem in conftest.RUN_BEFORE_CHROMIUM
