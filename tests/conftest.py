"""Shared fixtures of the core's tests (the thesis vehicles and the EPA cycles, loaded once) and the
hypothesis profile every run uses.

Hypothesis profile ``willans``: derandomised (the examples come from a fixed seed derived from each
test, so a run on CI and on a laptop try the same inputs and a pass is repeatable), no per-example
deadline (a loaded 2-core machine makes wall-clock deadlines flaky; the suite's time is watched by
the benchmark, not by pass/fail tests), and no example database written into the tree.
``HYPOTHESIS_PROFILE=explore`` selects a randomised profile with more examples for a local bug hunt.

No test writes into the tree: tests write under ``tmp_path``. The session compares ``git status`` of
the repository before and after the run and fails the run if a test added or changed a file (files a
developer changed before the run are not counted; ignored files such as caches are not seen).
"""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from willans_core.cycles import load_cycle
from willans_core.vehicles import all_vehicles, load_vehicle

settings.register_profile(
    "willans",
    derandomize=True,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("explore", parent=settings.get_profile("willans"), derandomize=False, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "willans"))


def _scan_installed_components_once() -> None:
    """Streamlit's AppTest looks for custom components in the metadata of every installed distribution, anew for
    each AppTest: 0.3-1 s of a page's 0.05-0.3 s run here (150 distributions). The installed packages do not
    change during a run, so the scan's answer is kept for the run (the suite makes about 600 AppTests)."""
    try:
        from streamlit.components.v2 import manifest_scanner
    except ImportError:  # a Streamlit without v2 components scans nothing
        return
    if not hasattr(manifest_scanner.scan_component_manifests, "cache_info"):
        manifest_scanner.scan_component_manifests = functools.cache(manifest_scanner.scan_component_manifests)


_scan_installed_components_once()


@pytest.fixture(scope="session")
def browser():
    """One headless system Chromium for the whole run: Playwright's sync API runs one instance at a time,
    so every browser test module shares this one (each test opens its own context and page)."""
    from browser_support import chromium_browser

    with chromium_browser() as b:
        yield b


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    """One ``streamlit run app.py`` per test process, shared by the browser test modules (its saved tunings in a
    temporary database). The security test starts its own: it plants hostile names, and opens a deep link on
    its server's first session. A traceback in the server's log fails the run."""
    from browser_support import running_app

    with running_app(tmp_path_factory.mktemp("browser-app")) as app:
        yield app
        assert "Traceback" not in app.log(), app.log()[-4000:]


@pytest.fixture(scope="session")
def paths(server, browser) -> dict[str, str]:
    """Screenshot name -> URL path of each page, read from the shared server's sidebar menu (the same for every
    server of this app)."""
    from browser_support import new_context, page_paths

    context = new_context(browser)
    try:
        return dict(page_paths(context.new_page(), server))
    finally:
        context.close()


@pytest.fixture(scope="session")
def bmw():
    """The 2017 BMW i3, the thesis's worked example (Tables 4.3, 4.4)."""
    return load_vehicle("bmw-i3-2017")


@pytest.fixture(scope="session")
def tesla():
    """The 2019 Tesla Model X Long Range, the thesis's validation vehicle (Table 4.7)."""
    return load_vehicle("tesla-model-x-lr-2019")


@pytest.fixture(scope="session")
def vehicles():
    """The eight thesis vehicles, in table order."""
    return all_vehicles()


@pytest.fixture(scope="module")
def rows():
    """The EPA catalogue's rows (assets/vehicles/epa_catalogue.csv), as the loader gives them."""
    from willans_core import catalogue

    return catalogue.load_catalogue()


@pytest.fixture(scope="module")
def fleet():
    """The whole catalogue's fleet fit at the default η_chrg (willans_core.fleet.fleet_results)."""
    from willans_core import fleet

    return fleet.fleet_results()


@pytest.fixture(scope="session")
def udds():
    return load_cycle("udds")


@pytest.fixture(scope="session")
def hwfet():
    return load_cycle("hwfet")


@pytest.fixture(scope="session")
def us06():
    return load_cycle("us06")


#: Test modules that never start Chromium: not through a browser, kaleido, or a page that asks whether Chromium is
#: there (the Report page and the server-side SVG buttons do). On a fresh machine scripts/setup_test.sh installs
#: Chromium in the background; these run first, meanwhile, and every other test waits for the install to be over
#: (``pytest_runtest_setup``). A module left out of this list waits too: that costs time, never a wrong result.
RUN_BEFORE_CHROMIUM = frozenset(
    {
        "test_catalogue",
        "test_chromium_wait",
        "test_cli",
        "test_cli_label",
        "test_cli_uncertainty",
        "test_closed_form",
        "test_cold",
        "test_cycles",
        "test_docs",
        "test_efficiency",
        "test_engine",
        "test_fitting",
        "test_fleet_point_in_interval",
        "test_fuzz_api",
        "test_hostile_cli",
        "test_import_graph",
        "test_install",
        "test_label",
        "test_lint",
        "test_logfit",
        "test_logplot",
        "test_logs_cli",
        "test_logs_dask",
        "test_logs_import",
        "test_netline",
        "test_package",
        "test_prediction",
        "test_real_world_docs",
        "test_sensitivity",
        "test_simulation",
        "test_spread",
        "test_state_access",
        "test_typecheck",
        "test_uncertainty",
        "test_uncertainty_calibration",
        "test_uploads",
        "test_vehicles",
        "test_whatif",
    }
)


def _module_name(item) -> str:
    return Path(str(item.fspath)).stem


def pytest_collection_modifyitems(session, config, items):
    """Run order: the tests that need no Chromium (they run while a fresh machine installs it), then the security
    group (the longest unit of work: started early, it does not end the run alone), then the rest in file order,
    where browser tests and AppTests alternate. ``scripts/setup_test.sh`` passes ``--no-loadscope-reorder`` so that
    pytest-xdist keeps this order.

    With the browser tests all together both workers drove Chromium at once, and in a fresh-machine run each
    browser module took 1.6-2.9 times its time in file order while the AppTests took 0.6 times theirs."""

    def part(item) -> int:
        if _module_name(item) in RUN_BEFORE_CHROMIUM:
            return 0
        if any(m.args == ("security",) for m in item.iter_markers("xdist_group")):
            return 1
        return 2

    items.sort(key=part)  # stable


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Every test outside RUN_BEFORE_CHROMIUM waits for a background install of Chromium to be over, before its
    fixtures are set up and its skip conditions are read."""
    if _module_name(item) not in RUN_BEFORE_CHROMIUM:
        from browser_support import wait_for_chromium_install

        wait_for_chromium_install()


REPO_ROOT = Path(__file__).resolve().parents[1]
_TREE_BEFORE: dict[str, str] | None = None


def _tree_state() -> dict[str, str] | None:
    """Path -> status and content hash of every changed or untracked file git sees (None outside a git checkout)."""
    try:
        out = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "status", "--porcelain=v1", "-z", "--untracked-files=all"],
            capture_output=True,
            timeout=60,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    state = {}
    for entry in out.stdout.decode("utf-8", "replace").split("\0"):
        if len(entry) < 4:
            continue
        path = entry[3:]
        try:
            stat = (REPO_ROOT / path).stat()
            state[path] = f"{entry[:2]} {stat.st_size} {stat.st_mtime_ns}"
        except OSError:
            state[path] = entry[:2]
    return state


def pytest_sessionstart(session):
    global _TREE_BEFORE
    _TREE_BEFORE = _tree_state()


def pytest_sessionfinish(session, exitstatus):
    if _TREE_BEFORE is None:
        return
    after = _tree_state()
    if after is None:
        return
    written = sorted(path for path, mark in after.items() if _TREE_BEFORE.get(path) != mark)
    if written:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        message = "tests wrote into the repository (use tmp_path): " + ", ".join(written[:20])
        if reporter is not None:
            reporter.write_line(message, red=True)
        if session.exitstatus == 0:
            session.exitstatus = 1
