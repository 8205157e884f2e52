"""Shared helpers for the browser tests and scripts/screenshots.py: start the app, drive chromium.

The app runs as a real ``streamlit run app.py`` on a free local port with its
saved-tunings database in a temporary folder; the browser is the system
chromium (``shutil.which("chromium")``) through Playwright's sync API, never a
browser that Playwright downloads.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCREENSHOT_DIR = ROOT / "docs" / "screenshots"

#: Every page of the app: (screenshot name, label of its link in the sidebar menu), in menu order.
#: The menu is ui.components.NAVIGATION (file, label, icon), so a page added to it is visited and
#: photographed too; the screenshot name is the label's first word ("Vehicle & cycle" -> vehicle).
#: The URL of each page is read from the menu's links in the browser (``page_paths``).
FALLBACK_PAGES = ["Home", "Vehicle & cycle", "Tune", "Plots", "Validate", "Compare", "Report"]


def _menu_labels() -> list[str]:
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    try:
        from ui.components import NAVIGATION
    except ImportError:
        return FALLBACK_PAGES
    return [label for _path, label, _icon in NAVIGATION]


PAGES = [(label.split()[0].lower(), label) for label in _menu_labels()]
#: Pages with no Plotly chart of their own (Home links to Learn; the Report page offers downloads and tables;
#: Real-world logs draws its charts once a trip is loaded).
PAGES_WITHOUT_CHARTS = {"home", "report", "real-world"}
MENU_LINKS = '[data-testid="stSidebar"] a[href]'

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 1400, "height": 2400}

CHART = '[data-testid="stPlotlyChart"] .js-plotly-plot'
EXCEPTION = '[data-testid="stException"]'


def require_browser():
    """Skip the calling test module when chromium or Playwright is missing; returns ``playwright.sync_api``.

    ``scripts/setup_test.sh`` installs both, so the README's test command never skips these tests.
    """
    import pytest

    if chromium_path() is None and not chromium_install_pending():
        pytest.skip(
            "chromium is not on PATH: the browser tests drive the system chromium (apt-get install chromium)",
            allow_module_level=True,
        )
    return pytest.importorskip("playwright.sync_api", reason="playwright is not installed (requirements-dev.txt)")


def chromium_path() -> str | None:
    return shutil.which("chromium")


#: Set by scripts/setup_test.sh when it installs Chromium in the background while the tests start: the file that
#: will hold apt-get's exit code once the install is over (its log is beside it, ``<file>.log``).
CHROMIUM_INSTALL_ENV = "WILLANS_CHROMIUM_INSTALL_STATUS"
#: The longest a test waits for that install [s] (apt-get took 15-45 s here; a slow mirror can take minutes).
CHROMIUM_INSTALL_WAIT_S = 900.0


def chromium_install_pending() -> bool:
    """True while scripts/setup_test.sh is still installing Chromium in the background."""
    status = os.environ.get(CHROMIUM_INSTALL_ENV)
    return bool(status) and not Path(status).exists()


def wait_for_chromium_install() -> None:
    """Return once a background install of Chromium (``CHROMIUM_INSTALL_ENV``) is over; raise if it failed.

    A wait on the install's own result file, polled; without a background install it returns at once.
    """
    status = os.environ.get(CHROMIUM_INSTALL_ENV)
    if not status:
        return
    path = Path(status)
    deadline = time.monotonic() + CHROMIUM_INSTALL_WAIT_S
    while not path.exists():
        if time.monotonic() > deadline:
            raise RuntimeError(f"apt-get has not installed chromium within {CHROMIUM_INSTALL_WAIT_S:.0f} s")
        time.sleep(0.2)
    code = path.read_text().strip()
    if code != "0":
        log = Path(f"{status}.log")
        tail = log.read_text(errors="replace")[-3000:] if log.exists() else "(no log)"
        raise RuntimeError(f"apt-get could not install chromium (exit code {code}):\n{tail}")


def free_port() -> int:
    with contextlib.closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Server:
    url: str
    process: subprocess.Popen
    log_path: Path
    tunings_db: Path
    paths: dict[str, str] = field(default_factory=dict)

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""


class PortTaken(RuntimeError):
    """The port picked by free_port() was taken by another process before streamlit bound it."""


def _wait_healthy(url: str, process: subprocess.Popen, log_path: Path, timeout: float) -> None:
    """Poll /_stcore/health until it answers ``ok`` (the server serves pages from then on)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            log = log_path.read_text(errors="replace")
            if "already in use" in log:
                raise PortTaken(log[-500:])
            raise RuntimeError(
                f"streamlit exited with code {process.returncode} before it was healthy:\n" + log[-4000:]
            )
        try:
            with urllib.request.urlopen(f"{url}/_stcore/health", timeout=2) as response:
                if response.status == 200 and response.read().strip() == b"ok":
                    return
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError):
            pass
        time.sleep(0.2)
    raise RuntimeError(f"streamlit was not healthy at {url} after {timeout:.0f} s:\n" + log_path.read_text()[-4000:])


#: Servers started here and not yet stopped: stopped at interpreter exit too (a benchmark case abandoned
#: after its timeout leaves its thread, never its server).
_RUNNING: set[subprocess.Popen] = set()


def _stop(process: subprocess.Popen) -> None:
    """Stop a server this module started, and what it started (kaleido's chromium for figure export).

    The server is the leader of a process group of its own (``start_new_session``, so the group's id is
    the server's pid); while the server has not been reaped that group is ours, and it is signalled by
    that id and nothing else: SIGTERM, then SIGKILL for the server after 10 s and for anything left in
    its group.
    """
    _RUNNING.discard(process)
    if process.poll() is not None:
        return
    group = process.pid
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(group, signal.SIGTERM)
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(group, signal.SIGKILL)  # children the server left behind (there should be none)


@atexit.register
def _stop_all() -> None:
    for process in list(_RUNNING):
        _stop(process)


@contextlib.contextmanager
def running_app(
    workdir: Path | None = None, timeout: float = 120.0, app_dir: Path = ROOT, port: int | None = None
) -> Iterator[Server]:
    """``streamlit run app.py`` on a free port (or ``port``), healthy on entry, stopped on exit.

    The saved-tunings database lives in ``workdir`` (a temporary folder if not
    given), so a run never touches the user's own tunings. ``app_dir`` is the folder holding
    app.py (this repository by default). The server's output goes to ``workdir/streamlit.log``.
    """
    with contextlib.ExitStack() as stack:
        if workdir is None:
            workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="willans-browser-")))
        workdir.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ)
        env["WILLANS_TUNINGS_DB"] = str(workdir / "tunings.sqlite")
        env["STREAMLIT_BROWSER_GATHER_USAGE_STATS"] = "false"
        log_path = workdir / "streamlit.log"
        # free_port() leaves a moment between finding a port and streamlit binding it; another process on
        # the machine can take it in between, and then streamlit exits at once saying so. That (and only
        # that) is met with a new port, at most three times; every other failure to start is raised.
        attempts = 1 if port else 3  # a port the caller chose is not swapped for another
        for attempt in range(attempts):
            chosen = port or free_port()
            url = f"http://127.0.0.1:{chosen}"
            with open(log_path, "wb") as log:
                process = subprocess.Popen(
                    _streamlit_cmd(chosen),
                    cwd=app_dir,
                    env=env,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
            _RUNNING.add(process)
            try:
                _wait_healthy(url, process, log_path, timeout)
            except PortTaken:
                _stop(process)
                if attempt == attempts - 1:
                    raise
                continue
            except BaseException:
                _stop(process)
                raise
            break
        stack.callback(_stop, process)
        yield Server(url=url, process=process, log_path=log_path, tunings_db=workdir / "tunings.sqlite")


def _streamlit_cmd(port: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "streamlit",
        "run",
        "app.py",
        "--server.port",
        str(port),
        "--server.address",
        "127.0.0.1",
        "--server.headless",
        "true",
        "--server.fileWatcherType",
        "none",
        "--server.runOnSave",
        "false",
        "--browser.gatherUsageStats",
        "false",
    ]


@contextlib.contextmanager
def chromium_browser() -> Iterator:
    """A headless system chromium through Playwright (raises RuntimeError if chromium is not on PATH)."""
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        raise RuntimeError("chromium is not on PATH; install the chromium package (apt-get install chromium)")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=path, headless=True, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


#: Upper bound of every wait on the page [ms]. A bound, not a pause: waits end as soon as their condition holds.
#: Generous because a loaded 2-core machine can take tens of seconds to draw the Tune page's charts.
WAIT_MS = 180_000


def new_context(browser, **kwargs):
    """A browser context with downloads on and the suite's wait on conditions (WAIT_MS, not Playwright's 30 s) as
    every step's bound; ``kwargs`` go to ``browser.new_context`` (a ``viewport`` replaces VIEWPORT)."""
    context = browser.new_context(**{"viewport": VIEWPORT, "accept_downloads": True, **kwargs})
    context.set_default_timeout(WAIT_MS)
    return context


def page_paths(page, server: Server) -> dict[str, str]:
    """Screenshot name -> URL path of each page, read from the links of the sidebar menu on the home page."""
    if server.paths:
        return server.paths
    page.goto(server.url + "/", wait_until="domcontentloaded")
    wait_for_app(page)
    page.wait_for_selector(MENU_LINKS, timeout=WAIT_MS)
    found = {}
    for link in page.locator(MENU_LINKS).all():
        label = link.inner_text().strip().splitlines()[-1].strip()  # the icon's ligature name comes first
        href = link.get_attribute("href") or ""
        found[label] = urllib.parse.urlparse(href).path.strip("/")
    missing = [label for _name, label in PAGES if label not in found]
    if missing:
        raise RuntimeError(f"the sidebar menu has no link for {missing}; it has {sorted(found)}")
    server.paths = {name: found[label] for name, label in PAGES}
    return server.paths


def page_url(server: Server, path: str, query: str = "") -> str:
    url = f"{server.url}/{path}"
    return f"{url}?{query}" if query else url


#: True once the app's script has run at least once and is not running now, and nothing on the page is stale:
#: Streamlit's own state on its root element (data-test-script-state: initial, running, rerunRequested,
#: notRunning), the marks it puts on elements from an older run (data-stale), and its loading skeletons.
IDLE_JS = """() => {
    const app = document.querySelector('[data-testid="stApp"]');
    if (!app || app.getAttribute('data-test-script-state') !== 'notRunning') return false;
    if (app.getAttribute('data-test-connection-state') !== 'CONNECTED') return false;
    if (document.querySelector('[data-stale="true"]')) return false;
    if (document.querySelector('[data-testid="stSkeleton"]')) return false;
    // A session's first page draws the rest of itself after its first chart (ui.components.rest_of_page).
    if (document.querySelector('.st-key-willans_rest_pending')) return false;
    // Data frames on screen have drawn their grid (one inside a collapsed expander or a hidden tab never draws).
    const frames = Array.from(document.querySelectorAll('[data-testid="stDataFrame"]')).filter(
        f => f.offsetParent !== null && !f.closest('details:not([open])') && f.getBoundingClientRect().height > 0);
    return frames.every(f => f.querySelector('[data-testid="data-grid-canvas"]'));
}"""


def wait_for_app(page, timeout: float = WAIT_MS) -> None:
    """Wait until the script run is over and its output is drawn.

    The page has its title (every page calls st.title), Streamlit says the script is not running and
    no element is stale (``IDLE_JS``), and every data frame has drawn its grid: conditions on the
    page's own state, never a fixed wait.
    """
    page.wait_for_selector('[data-testid="stMain"] h1', timeout=timeout)
    try:
        page.wait_for_function(IDLE_JS, timeout=timeout, polling=100)
    except Exception as exc:  # say what the page was waiting on
        raise AssertionError(f"the app did not settle within {timeout / 1000:.0f} s: {page_state(page)}") from exc


def page_state(page) -> dict:
    """What IDLE_JS looks at, for a failure message."""
    return page.evaluate(
        """() => {
            const app = document.querySelector('[data-testid="stApp"]');
            return {
                url: location.href,
                script: app && app.getAttribute('data-test-script-state'),
                connection: app && app.getAttribute('data-test-connection-state'),
                stale: document.querySelectorAll('[data-stale="true"]').length,
                skeletons: document.querySelectorAll('[data-testid="stSkeleton"]').length,
                frames_without_grid: Array.from(document.querySelectorAll('[data-testid="stDataFrame"]'))
                    .filter(f => f.offsetParent !== null && !f.closest('details:not([open])') && f.getBoundingClientRect().height > 0)
                    .filter(f => !f.querySelector('[data-testid="data-grid-canvas"]')).length,
            };
        }"""
    )


def wait_for_quiet_dom(page, quiet_ms: int = 250, timeout: float = 30_000) -> None:
    """Wait until the DOM has not changed for ``quiet_ms`` milliseconds."""
    page.evaluate(
        """([quietMs, timeoutMs]) => new Promise((resolve, reject) => {
            let timer = setTimeout(done, quietMs);
            const observer = new MutationObserver(() => { clearTimeout(timer); timer = setTimeout(done, quietMs); });
            const giveUp = setTimeout(() => { observer.disconnect(); reject(new Error('the DOM did not settle')); }, timeoutMs);
            function done() { observer.disconnect(); clearTimeout(giveUp); resolve(); }
            observer.observe(document.body, {childList: true, subtree: true, attributes: true, characterData: true});
        })""",
        [quiet_ms, timeout],
    )


#: The most significant digits a chart's tick label may show (float noise once made a tick read 94.73666426700259535).
MAX_TICK_DIGITS = 6
#: A JS function: the significant digits of the number a tick label shows (0 if it shows no number). A sign,
#: thousands separators, an SI or % suffix, an exponent and leading zeros do not count.
SIG_DIGITS_JS = r"""(s) => {
    let t = s.replace(/\u2212/g, '-').replace(/[,\u2009\u202f ]/g, '').replace(/^[-+]/, '');
    t = t.replace(/[kMGTmµunp%]$/, '');
    if (!/^\d*\.?\d+(e[-+]?\d+)?$/i.test(t)) return 0;
    t = t.replace(/e.*$/i, '').replace('.', '').replace(/^0+/, '');
    return t.length;
  }"""
#: Tick labels of the charts matched by the locator it is evaluated on (``evaluate_all``) that show more than
#: MAX_TICK_DIGITS significant digits.
LONG_TICKS_JS = (
    f"(charts) => {{ const sigDigits = {SIG_DIGITS_JS}; return charts.flatMap((c) => [...c.querySelectorAll("
    f"'.xtick text, .ytick text')].map((t) => t.textContent.trim())).filter((s) => sigDigits(s) > {MAX_TICK_DIGITS}); }}"
)

#: The Tune page's in-browser panel (ui/tune_component): an iframe that draws its own Plotly charts.
TUNE_PANEL = 'iframe[src*="willans_tune"]'
_CHART_COUNT = """() => {
    const plots = Array.from(document.querySelectorAll('[data-testid="stPlotlyChart"] .js-plotly-plot'));
    if (!plots.every(p => p.querySelector('svg.main-svg') !== null)) return -1;
    const panel = document.querySelector('iframe[src*="willans_tune"]');
    if (!panel) return plots.length;
    const w = panel.contentWindow;
    if (!w || !w.willansTune || !w.willansTune.lastRender) return -1;
    const inPanel = Array.from(w.document.querySelectorAll('.js-plotly-plot'));
    return inPanel.every(p => p.querySelector('svg.main-svg') !== null) ? plots.length + inPanel.length : -1;
}"""


def wait_for_charts(page, minimum: int = 1, timeout: float = WAIT_MS) -> int:
    """Wait until at least ``minimum`` Plotly charts have drawn their SVG; returns how many are on the page.

    Charts drawn by the Tune page's in-browser panel count too.
    """
    page.wait_for_function(f"(minimum) => ({_CHART_COUNT})() >= minimum", arg=minimum, timeout=timeout)
    wait_for_app(page, timeout)  # the run is over and nothing is stale
    return page.evaluate(_CHART_COUNT)


def exceptions(page) -> list[str]:
    return [e.inner_text() for e in page.locator(EXCEPTION).all()]


ERROR_ALERT = '[data-testid="stAlertContentError"]'


def tune_panel(page):
    """The frame of the Tune page's in-browser panel, or None on other pages."""
    return next((f for f in page.frames if "willans_tune" in f.url), None)


def assert_healthy(page) -> None:
    """No exception, error message or dialog on the page, and no JavaScript error (a page that collects them in
    ``page.js_errors``)."""
    assert not exceptions(page), exceptions(page)[0][:2000]
    errors = page.locator(ERROR_ALERT).all_inner_texts()
    assert not errors, errors
    dialogs = page.locator('[role="dialog"]').all_inner_texts()
    assert not dialogs, dialogs
    assert not getattr(page, "js_errors", []), page.js_errors


def assert_page_drew(page, name: str) -> None:
    """The page has its title and the sidebar's selection, every chart on it has drawn (Plotly adds its SVG once
    the data are plotted; the Tune page's charts are in its in-browser panel), and nothing went wrong."""
    if name not in PAGES_WITHOUT_CHARTS:
        charts = wait_for_charts(page)
        assert charts >= 1, name
        frame = tune_panel(page)
        drawn = page.locator(f"{CHART} svg.main-svg").count()
        drawn += frame.locator(".js-plotly-plot svg.main-svg").count() if frame else 0
        assert drawn >= charts, name
    assert page.locator("h1").first.inner_text().strip(), f"{name}: the page has a title"
    assert "Current selection" in sidebar(page), name
    assert_healthy(page)


def assert_accessory_sweep_is_readable(page) -> None:
    """On the Plots page: the accessory-load sweep's ME_net panel once zig-zagged over float noise, with one tick
    reading 94.73666426700259535. It is drawn flat with a note, and every tick is short."""
    from playwright.sync_api import expect

    page.locator('[data-testid="stButtonGroup"] button', has_text="accessory load").first.click()
    wait_for_app(page)
    chart = page.locator(CHART, has=page.locator(".gtitle", has_text="accessory load")).first
    expect(chart.locator(".annotation-text", has_text="ME_net does not depend")).to_have_count(1, timeout=WAIT_MS)
    ticks = chart.locator(".xtick text, .ytick text").all_text_contents()
    assert ticks, "the sweep has axes with ticks"
    long = chart.evaluate_all(LONG_TICKS_JS)  # the rule tests/test_figures_render.py applies to every figure
    assert not long, long


def open_page(page, server: Server, path: str, query: str = "", charts: bool = True) -> int:
    """Go to a page and wait for it (and its charts) to render; returns the chart count."""
    page.goto(page_url(server, path, query), wait_until="domcontentloaded")
    if charts:
        return wait_for_charts(page)
    wait_for_app(page)
    return 0


def screenshot(page, name: str, folder: Path) -> Path:
    """A full-page PNG of what the browser shows, after the charts have drawn, as ``folder/<name>.png``.

    There is no default folder: tests pass their ``tmp_path``; only scripts/screenshots.py writes the
    README's pictures (docs/screenshots).
    """
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.png"
    # A picture, not a test: let Plotly's transitions and the grids' animation frames finish, so the PNG
    # does not catch a half-drawn chart (the DOM quiet for a moment, then two frames).
    wait_for_quiet_dom(page)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    page.screenshot(path=str(path), full_page=True)
    return path


def save_all_screenshots(
    server: Server,
    browser,
    folder: Path = SCREENSHOT_DIR,
    *,
    viewport: dict | None = None,
    pages: list[str] | None = None,
    suffix: str = "",
    full_page: bool = True,
) -> list[Path]:
    """Visit every page (or those named in ``pages``) with the default selection and save ``folder/<page><suffix>.png``.

    ``viewport`` is the browser window (default ``VIEWPORT``); ``full_page=False`` saves only what the window
    shows (a laptop's 1366 x 768, for example).
    """
    context = new_context(browser, viewport=viewport or VIEWPORT)
    try:
        page = context.new_page()
        paths = page_paths(page, server)
        out = []
        for name, _label in PAGES:
            if pages is not None and name not in pages:
                continue
            open_page(page, server, paths[name], charts=name not in PAGES_WITHOUT_CHARTS)
            problems = exceptions(page)
            if problems:
                raise RuntimeError(f"page {name!r} shows an exception: {problems[0][:500]}")
            if full_page:
                out.append(screenshot(page, name + suffix, folder))
            else:
                folder.mkdir(parents=True, exist_ok=True)
                path = folder / f"{name}{suffix}.png"
                wait_for_quiet_dom(page)
                page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
                page.screenshot(path=str(path))
                out.append(path)
        return out
    finally:
        context.close()


#: Records, from before a click on, every status line (with its state icon), progress text and whether
#: Streamlit's header running widget appeared. A MutationObserver sees each state the DOM passes through.
RUNNING_RECORDER = """() => {
  const seen = window.__seen = {statuses: [], progress: [], header: false};
  const label = (s) => (s.querySelector('[data-testid="stMarkdownContainer"]') || s).innerText.replace(/\\s+/g, ' ').trim();
  const add = (list, item) => { if (item && !list.includes(item)) list.push(item); };
  const look = () => {
    for (const s of document.querySelectorAll('[data-testid="stExpander"] summary')) {
      const icon = s.querySelector('[data-testid="stExpanderIconSpinner"]') ? 'running'
        : s.querySelector('[data-testid="stExpanderIconCheck"]') ? 'complete' : 'plain';
      add(seen.statuses, icon + ': ' + label(s));
    }
    for (const p of document.querySelectorAll('[data-testid="stProgress"]')) add(seen.progress, p.innerText.trim());
    if (document.querySelector('[data-testid="stHeader"] [data-testid="stStatusWidgetRunningIcon"]')) seen.header = true;
  };
  new MutationObserver(look).observe(document.body, {childList: true, subtree: true, characterData: true});
  look();
}"""


def sidebar(page) -> str:
    """The sidebar's text (the current selection and its parameter lines)."""
    return page.locator('[data-testid="stSidebar"]').inner_text()


def wait_for_param(page, key: str, value: str, timeout: float = WAIT_MS) -> None:
    """Wait until the address bar's ``key`` parameter is ``value``: the server has run with what a click or an
    upload sent (a wait for the app to be idle alone can end before that run has started)."""
    page.wait_for_function(
        "([k, v]) => new URLSearchParams(location.search).get(k) === v", arg=[key, value], timeout=timeout
    )


def query(page) -> dict[str, str]:
    """The page's link query parameters, as the address bar shows them."""
    return dict(urllib.parse.parse_qsl(urllib.parse.urlparse(page.url).query))


#: Browser contexts shared by the browser test modules that ask for one (``shared_context``), by browser.
_SHARED_CONTEXTS: dict[int, object] = {}


def shared_context(browser):
    """One ``new_context`` per browser, shared by the test modules that ask for it: the app's JavaScript is fetched
    and compiled once per browser, not once per module (each new context compiles it again).

    The context is never closed here: it closes with its browser. Callers open a page per test (a page is a
    Streamlit session of its own), set the page's viewport if they need another, and close their pages.
    """
    context = _SHARED_CONTEXTS.get(id(browser))
    if context is None or context.browser is not browser or not browser.is_connected():
        context = new_context(browser)
        _SHARED_CONTEXTS[id(browser)] = context
    return context
