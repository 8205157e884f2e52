"""Load harness: a classroom on one server. Simultaneous sessions, each on its own vehicle's Tune page,
move sliders, release them and press Auto-fit for a fixed time; errors, state leaks and latency.

Run from the repository root::

    python benchmarks/load_test.py                        # 20 sessions (3 in Chromium) for 60 s
    python benchmarks/load_test.py --sessions 20 --browsers 0 --duration 30 --json artifacts/load.json

It starts ``streamlit run app.py`` on a free local port (loopback only) and drives it two ways:

* **protocol sessions** (most of them) speak Streamlit's own websocket protocol, as the browser does:
  they open ``/_stcore/stream``, send ``BackMsg.rerun_script`` with the page, the page's query string
  and the widget states (``streamlit.proto``), and read the ``ForwardMsg`` stream until
  ``script_finished``. The Tune sliders are the in-browser panel (ui/tune_component): a slider move is
  evaluated in the browser, which sends the server the panel's value (``{"seq", "params", "locks"}``, a
  JSON widget state of the component's widget id) at most four times a second while dragging and once
  on release; the panel lives in a fragment, so that rerun names the fragment (``fragment_id``), as the
  browser's does. A protocol session sends exactly that: a drag is one to three such values 250 ms
  apart, a release the last one. *Auto-fit* is one rerun with the button's trigger. Like a browser it
  sends back every widget value it holds and the hashes of the messages it has (the server then sends
  references). The time from sending to ``script_finished`` is the **server-side interaction latency**:
  what a user on their own computer waits for, before their own browser draws, with no browser
  rendering of this shared 2-core machine in it.
* **browser sessions** (``--browsers``, default 3) are real headless Chromium pages doing the same
  with the keyboard and the Auto-fit button; their latency (key press to the page redrawn, page idle)
  includes drawing on this machine and is reported apart, as a check that real pages keep working
  under the load.

A session acts like a person: an interaction, then a pause (``--think``, uniform in a range, seeded)
before the next, so 20 sessions are 20 people, not a flood. State leaks: after every interaction a
protocol session checks that the page's sidebar shows its own vehicle and its own last value, and at
the end every session checks once more. Bounded: a fixed number of sessions, a fixed duration, every
wait with a timeout, traffic only to 127.0.0.1; the server is stopped at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import json
import os
import random
import re
import statistics
import sys
import time
import urllib.parse
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))


def _browser_support():
    """tests/browser_support.py of this harness, loaded from its file (not whatever ``tests`` is on sys.path)."""
    name = "willans_bench_browser_support"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, REPO_ROOT / "tests" / "browser_support.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


SLIDER_LABEL = "marginal efficiency ME [%]"
PANEL_KEY = "w_tune"  # the Tune panel's widget key (ui.state.TUNE_WIDGET)
AUTOFIT_KEY = "w_autofit"
ME_LOW, ME_HIGH, ME_STEP = 60.0, 100.0, 0.1  # the Tune panel's ME slider [%]
SEND_INTERVAL_S = 0.25  # the panel sends at most four values a second while a slider is dragged
SIDEBAR_ME = re.compile(r"ME \*\*(\d+\.\d\d) %\*\*")
# Browser pages.
PANEL_FRAME = 'iframe[src*="willans_tune"]'
SIDEBAR = '[data-testid="stSidebar"]'
EXCEPTION = '[data-testid="stException"]'
#: Every wait on the server or a page gives up after this long and is reported as an error.
WAIT_S = 60.0
#: A session's first page (before the clock starts) may take longer: every session opens at once.
FIRST_PAGE_S = 180.0


@dataclass
class SessionReport:
    vehicle_id: str
    kind: str  # "protocol" or "browser"
    slider_s: list[float] = field(default_factory=list)
    autofit_s: list[float] = field(default_factory=list)
    server_cpu_note: str = ""
    errors: list[str] = field(default_factory=list)
    leaked: bool = False

    @property
    def interactions(self) -> int:
        return len(self.slider_s) + len(self.autofit_s)


@dataclass
class Stats:
    count: int
    p50_s: float
    p95_s: float
    max_s: float

    @classmethod
    def of(cls, values: list[float]) -> Stats:
        if not values:
            return cls(0, float("nan"), float("nan"), float("nan"))
        return cls(len(values), statistics.median(values), percentile(values, 95), max(values))

    def text(self) -> str:
        if not self.count:
            return "none"
        return f"n {self.count}, p50 {1000 * self.p50_s:.0f} ms, p95 {1000 * self.p95_s:.0f} ms, max {1000 * self.max_s:.0f} ms"


@dataclass
class LoadReport:
    sessions: int
    browsers: int
    duration_s: float
    think_s: tuple[float, float]
    errors: list[str]
    leaks: list[str]
    server: Stats  # every protocol interaction (slider releases and Auto-fit)
    server_slider: Stats
    server_autofit: Stats
    browser: Stats  # browser sessions, rendering included
    server_cpu_s: float | None  # CPU the streamlit process used during the timed part
    server_rss_mb: (
        tuple[float, float] | None
    )  # the streamlit process's resident memory when the clock started, at the end
    per_session: list[dict]

    @property
    def interactions(self) -> int:
        return sum(s["interactions"] for s in self.per_session)

    @property
    def ok(self) -> bool:
        return not self.errors and not self.leaks and self.interactions > 0

    # Kept for callers of the old single-figure report.
    @property
    def p50_s(self) -> float:
        return self.server.p50_s

    @property
    def p95_s(self) -> float:
        return self.server.p95_s


def percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, round(q / 100 * (len(ordered) - 1))))
    return ordered[index]


def session_vehicles(n: int) -> list[str]:
    """``n`` different vehicle ids: the eight thesis vehicles, then EPA catalogue vehicles."""
    from willans_core import catalogue_vehicles, vehicle_ids

    ids = list(vehicle_ids())
    ids += [v.vehicle_id for v in catalogue_vehicles() if v.vehicle_id not in set(ids)]
    if len(ids) < n:
        raise RuntimeError(f"only {len(ids)} different vehicles are available for {n} sessions")
    return ids[:n]


# --------------------------------------------------------------------------- protocol sessions


class ProtocolSession:
    """One Streamlit session over the websocket, as a browser tab would open it."""

    def __init__(self, base_url: str, page: str, query: str):
        self.ws_url = base_url.replace("http://", "ws://") + "/_stcore/stream"
        self.origin = base_url
        self.page = page
        self.query = query
        self.page_script_hash = ""
        self.ws = None
        self.widgets: dict[str, object] = {}  # user key -> element proto (button, component)
        self.fragments: dict[str, str] = {}  # user key -> id of the fragment the widget is drawn in ("" if none)
        self.values: dict[str, object] = {}  # widget id -> the last value sent (a browser keeps sending it)
        self.panel_changed = False  # the panel's arguments came again in full (a change made on the server)
        self.sidebar: dict[tuple, str] = {}
        self.exceptions: list[str] = []
        self.alerts: list[str] = []
        # Hashes of the cacheable messages received: a browser keeps those messages and lists their hashes in
        # each rerun request, and the server then sends a reference instead of a message the browser has.
        self.cached_hashes: set[str] = set()

    async def connect(self) -> None:
        import websockets

        self.ws = await asyncio.wait_for(
            websockets.connect(
                self.ws_url,
                subprotocols=["streamlit"],
                origin=self.origin,
                max_size=64 * 2**20,
                open_timeout=WAIT_S,
                ping_interval=None,
            ),
            WAIT_S,
        )

    async def close(self) -> None:
        if self.ws is not None:
            await self.ws.close()

    async def rerun(self, widget_states: list | None = None, first: bool = False, fragment_id: str = "") -> float:
        """Send one rerun (of ``fragment_id`` alone, if given) and read until it has finished; returns the seconds.

        ``first``: the session's first page, which may wait up to FIRST_PAGE_S (every session opens at once).
        """
        from streamlit.proto.BackMsg_pb2 import BackMsg
        from streamlit.proto.ForwardMsg_pb2 import ForwardMsg

        msg = BackMsg()
        cs = msg.rerun_script
        cs.query_string = self.query
        cs.page_name = self.page if not self.page_script_hash else ""
        cs.page_script_hash = self.page_script_hash
        cs.fragment_id = fragment_id
        cs.cached_message_hashes.extend(sorted(self.cached_hashes))
        sent = dict(self.values)
        for state in widget_states or []:
            sent[state.id] = state
            if state.WhichOneof("value") != "trigger_value":  # a trigger is sent once; a value stays
                self.values[state.id] = state
        cs.widget_states.widgets.extend(sent.values())
        if not fragment_id:  # a full run draws the whole sidebar again; a fragment's run only what it owns
            self.sidebar.clear()
        self.exceptions.clear()
        self.alerts.clear()
        started = time.perf_counter()
        await self.ws.send(msg.SerializeToString())
        limit = FIRST_PAGE_S if first else WAIT_S
        deadline = started + limit
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                raise TimeoutError(f"no script_finished within {limit:.0f} s")
            data = await asyncio.wait_for(self.ws.recv(), remaining)
            fwd = ForwardMsg()
            fwd.ParseFromString(data)
            kind = fwd.WhichOneof("type")
            if fwd.metadata.cacheable and fwd.hash:
                self.cached_hashes.add(fwd.hash)
            if kind == "navigation":  # the page that ran (new_session names the main script)
                self.page_script_hash = fwd.navigation.page_script_hash or self.page_script_hash
            elif kind == "page_info_changed":  # the page's URL, which a browser sends back on its next rerun
                self.query = fwd.page_info_changed.query_string
            elif kind == "delta":
                self._delta(fwd)
            elif kind == "page_not_found":
                raise RuntimeError(f"page {self.page!r} not found")
            elif kind == "script_finished":
                status = fwd.script_finished
                if status in (ForwardMsg.FINISHED_SUCCESSFULLY, ForwardMsg.FINISHED_FRAGMENT_RUN_SUCCESSFULLY):
                    return time.perf_counter() - started
                if status == ForwardMsg.FINISHED_WITH_COMPILE_ERROR:
                    raise RuntimeError("the page did not compile")
                # FINISHED_EARLY_FOR_RERUN: another rerun follows (a callback's st.rerun); keep reading.

    def _delta(self, fwd) -> None:
        delta = fwd.delta
        if delta.WhichOneof("type") != "new_element":
            return
        element = delta.new_element
        which = element.WhichOneof("type")
        path = tuple(fwd.metadata.delta_path)
        if which in ("button", "component_instance"):
            proto = getattr(element, which)
            key = proto.id.rsplit("-", 1)[-1] if "-" in proto.id else proto.id
            self.widgets[key] = proto
            self.fragments[key] = delta.fragment_id
            self.panel_changed |= which == "component_instance"
        elif which == "markdown" and path[:1] == (1,):  # RootContainer.SIDEBAR
            self.sidebar[path] = element.markdown.body
        elif which == "exception":
            self.exceptions.append(f"{element.exception.type}: {element.exception.message}")
        elif which == "alert":
            self.alerts.append(element.alert.body)

    def sidebar_text(self) -> str:
        return "\n".join(self.sidebar[k] for k in sorted(self.sidebar))

    def shown_me(self) -> str | None:
        found = SIDEBAR_ME.search(self.sidebar_text())
        return found.group(1) if found else None

    def widget(self, key: str):
        proto = self.widgets.get(key)
        if proto is None:
            raise RuntimeError(f"the page has no widget {key!r} (has {sorted(self.widgets)})")
        return proto


def _panel_state(widget_id: str, seq: str, params: dict, locks: list[str]):
    """The Tune panel's value as its frontend sends it (``setComponentValue`` with ``dataType: "json"``)."""
    from streamlit.proto.WidgetStates_pb2 import WidgetState

    value = {"seq": seq, "params": params, "locks": locks}
    return WidgetState(id=widget_id, json_value=json.dumps(value, separators=(",", ":")))


def _panel_params(proto) -> dict:
    """The four tuned values (SI) the server last gave the panel (its ``params`` argument)."""
    params = json.loads(proto.json_args)["params"]
    return dict(json.loads(params) if isinstance(params, str) else params)  # JSON text (ui/tune_component)


def _trigger_state(widget_id: str):
    from streamlit.proto.WidgetStates_pb2 import WidgetState

    return WidgetState(id=widget_id, trigger_value=True)


def _own_url(session: ProtocolSession, vehicle_id: str, me: str | None) -> bool:
    """The URL the server last gave this session names its own vehicle (and, if given, its ME as a fraction)."""
    query = urllib.parse.parse_qs(session.query)
    if query.get("vehicle") != [vehicle_id]:
        return False
    return me is None or abs(float(query.get("me", ["nan"])[0]) - float(me) / 100) < 5e-7


async def _protocol_session(
    base_url: str, page: str, vehicle, start, duration_s: float, think, rng: random.Random, report: SessionReport
) -> None:
    session = ProtocolSession(base_url, page, f"vehicle={vehicle.vehicle_id}")
    mount = f"load{rng.randrange(16**8):08x}"  # the panel instance's name in its values' seq, as the frontend's
    try:
        await session.connect()
        await session.rerun(first=True)
        if vehicle.name not in session.sidebar_text():
            raise RuntimeError(f"the first page shows {session.sidebar_text()[:200]!r}, not {vehicle.name}")
        panel = session.widget(PANEL_KEY)
        fragment = session.fragments[PANEL_KEY]
        button = session.widget(AUTOFIT_KEY)
        params = _panel_params(panel)
        session.panel_changed = False
        deadline = await start(duration_s)
        step = seq = 0
        while time.monotonic() < deadline:
            await asyncio.sleep(think())
            if time.monotonic() >= deadline:
                break
            step += 1
            if step % 5 == 0:  # every fifth interaction is Auto-fit, the others slider drags and releases
                latency = await session.rerun([_trigger_state(button.id)])
                report.autofit_s.append(latency)
                expected = None  # the fit decides the value; it must still be this session's vehicle
            else:
                # The panel's current values: its arguments after a server-side change, else what it sent last.
                if session.panel_changed:
                    panel = session.widgets[PANEL_KEY]
                    params = _panel_params(panel)
                    session.panel_changed = False
                current = round(100 * params["marginal_efficiency"], 1)
                direction = rng.choice([-1, 1])
                for _ in range(rng.choice([1, 1, 2, 3])):  # values sent while dragging, the last one on release
                    moved = min(ME_HIGH, max(ME_LOW, round(current + direction * ME_STEP * rng.choice([1, 5, 10]), 1)))
                    current = moved
                    params["marginal_efficiency"] = round(moved / 100, 6)
                    seq += 1
                    sent_at = time.perf_counter()
                    state = _panel_state(panel.id, f"{mount}:{seq}", params, [])
                    report.slider_s.append(await session.rerun([state], fragment_id=fragment))
                    await asyncio.sleep(max(0.0, SEND_INTERVAL_S - (time.perf_counter() - sent_at)))
                expected = f"{current:.2f}"
            if session.exceptions:
                report.errors.append(f"{vehicle.vehicle_id}: {session.exceptions[0][:300]}")
                break
            text = session.sidebar_text()
            if (
                vehicle.name not in text
                or (expected is not None and session.shown_me() != expected)
                or not _own_url(session, vehicle.vehicle_id, expected)
            ):
                report.leaked = True
                report.errors.append(
                    f"{vehicle.vehicle_id}: after an interaction the sidebar says {text[:200]!r} and the URL "
                    f"{session.query[:120]!r} (expected {vehicle.name}" + (f" at ME {expected} %)" if expected else ")")
                )
                break
        # A last full rerun with no change: the session still shows its own vehicle and value.
        before = session.shown_me()
        await session.rerun()
        if (
            vehicle.name not in session.sidebar_text()
            or session.shown_me() != before
            or not _own_url(session, vehicle.vehicle_id, before)
        ):
            report.leaked = True
            report.errors.append(f"{vehicle.vehicle_id}: at the end the sidebar says {session.sidebar_text()[:200]!r}")
    except Exception as exc:  # noqa: BLE001 - a failed session is reported, not raised
        report.errors.append(f"{vehicle.vehicle_id} (protocol): {type(exc).__name__}: {str(exc)[:300]}")
        await start(duration_s, failed=True)
    finally:
        await session.close()


# --------------------------------------------------------------------------- browser sessions


async def _idle(page) -> None:
    """Streamlit's own state: the script has run and is not running, nothing on the page is stale."""
    await page.wait_for_function(_browser_support().IDLE_JS, timeout=WAIT_S * 1000)


def _panel_frame(page):
    return next((f for f in page.frames if "willans_tune" in f.url), None)


async def _browser_session(
    browser, base_url: str, page_path: str, vehicle, start, duration_s: float, think, report: SessionReport
) -> None:
    context = await browser.new_context(viewport={"width": 1400, "height": 1100})
    page = await context.new_page()
    value = round(100 * vehicle.preset.marginal_efficiency, 2)
    try:
        await page.goto(
            f"{base_url}/{page_path}?vehicle={vehicle.vehicle_id}",
            wait_until="domcontentloaded",
            timeout=FIRST_PAGE_S * 1000,
        )
        await page.wait_for_function(
            "([sel, name]) => (document.querySelector(sel)?.innerText || '').includes(name)",
            arg=[SIDEBAR, vehicle.name],
            timeout=FIRST_PAGE_S * 1000,
        )
        await page.wait_for_function(_browser_support().IDLE_JS, timeout=FIRST_PAGE_S * 1000)
        await page.locator(PANEL_FRAME).wait_for(state="attached", timeout=WAIT_S * 1000)
        frame = _panel_frame(page)
        slider = frame.get_by_role("slider", name=SLIDER_LABEL)
        await slider.wait_for(state="attached", timeout=FIRST_PAGE_S * 1000)
        autofit = page.get_by_role("button", name="Auto-fit")
        deadline = await start(duration_s)  # every session is on its page before the clock starts
        direction, step = 1, 0
        shown = f"{value:.2f}"
        while time.monotonic() < deadline:
            await asyncio.sleep(think())
            if time.monotonic() >= deadline:
                break
            step += 1
            await _idle(page)  # like a person, act on a page that has finished drawing
            if step % 5 == 0:
                started = time.perf_counter()
                await autofit.click()
                await page.locator('[data-testid="stAlert"]', has_text="Auto-fit").first.wait_for(timeout=WAIT_S * 1000)
                await _idle(page)
                report.autofit_s.append(time.perf_counter() - started)
                shown = await page.locator(SIDEBAR).inner_text()
                found = re.search(r"ME (\d+\.\d\d) %", shown)
                shown = found.group(1) if found else shown
                continue
            if step % 4 == 0:
                direction = -direction
            started = time.perf_counter()
            await slider.press("ArrowRight" if direction > 0 else "ArrowLeft")
            wanted = f"{float(await slider.input_value()):.2f}"  # the panel's own (client-side) value
            if wanted == shown:  # at an end of the range
                direction = -direction
                continue
            await page.wait_for_function(
                "([sel, text]) => (document.querySelector(sel)?.innerText || '').includes(text)",
                arg=[SIDEBAR, f"ME {wanted} %"],
                timeout=WAIT_S * 1000,
            )
            await _idle(page)
            report.slider_s.append(time.perf_counter() - started)
            shown = wanted
            if await page.locator(EXCEPTION).count():
                report.errors.append(f"{vehicle.vehicle_id}: {await page.locator(EXCEPTION).first.inner_text()}"[:300])
                break
        await _idle(page)
        text = await page.locator(SIDEBAR).inner_text()
        if vehicle.name not in text or f"ME {shown} %" not in text:
            report.leaked = True
            report.errors.append(
                f"{vehicle.vehicle_id}: sidebar shows {text[:200]!r}, expected {vehicle.name} at ME {shown} %"
            )
    except Exception as exc:  # noqa: BLE001 - a failed session is reported, not raised
        report.errors.append(f"{vehicle.vehicle_id} (browser): {type(exc).__name__}: {str(exc)[:300]}")
        await start(duration_s, failed=True)
    finally:
        await context.close()


# --------------------------------------------------------------------------- orchestration


def _process_rss_mb(pid: int) -> float | None:
    """Resident memory of a process [MB], from /proc (None where there is no /proc)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, IndexError, ValueError):
        return None
    return None


def _process_cpu_s(pid: int) -> float | None:
    """CPU seconds (user + system) a process has used, from /proc (None where there is no /proc)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


async def _run(base_url: str, pid: int, vehicles: list, browsers: int, duration_s: float, think_s, seed: int):
    reports = [
        SessionReport(vehicle_id=v.vehicle_id, kind="browser" if i < browsers else "protocol")
        for i, v in enumerate(vehicles)
    ]
    ready = {"count": 0, "deadline": None, "cpu0": None, "rss0": None}
    all_ready = asyncio.Event()

    async def start(duration: float, failed: bool = False) -> float:
        """A barrier: returns the common deadline once every session has loaded (or failed)."""
        ready["count"] += 1
        if ready["count"] == len(vehicles):
            ready["deadline"] = time.monotonic() + duration
            ready["cpu0"] = _process_cpu_s(pid)
            ready["rss0"] = _process_rss_mb(pid)
            all_ready.set()
        if not failed:
            await asyncio.wait_for(all_ready.wait(), 10 * WAIT_S)
        return ready["deadline"] or 0.0

    def thinker(i: int):
        rng = random.Random(seed * 1000 + i)
        return (lambda: rng.uniform(*think_s)), rng

    tasks = []
    playwright = browser = None
    try:
        if browsers:
            from playwright.async_api import async_playwright

            bs = _browser_support()
            path = bs.chromium_path()
            if path is None:
                raise RuntimeError(
                    "chromium is not on PATH; install it (apt-get install chromium) or pass --browsers 0"
                )
            playwright = await async_playwright().start()
            browser = await playwright.chromium.launch(executable_path=path, headless=True, args=bs.CHROMIUM_ARGS)
        for i, (vehicle, report) in enumerate(zip(vehicles, reports, strict=True)):
            think, rng = thinker(i)
            if report.kind == "browser":
                tasks.append(_browser_session(browser, base_url, "Tune", vehicle, start, duration_s, think, report))
            else:
                tasks.append(_protocol_session(base_url, "Tune", vehicle, start, duration_s, think, rng, report))
        await asyncio.gather(*tasks)
    finally:
        if browser is not None:
            await browser.close()
        if playwright is not None:
            await playwright.stop()
    cpu1 = _process_cpu_s(pid)
    cpu = cpu1 - ready["cpu0"] if cpu1 is not None and ready["cpu0"] is not None else None
    rss1 = _process_rss_mb(pid)
    rss = (ready["rss0"], rss1) if ready["rss0"] is not None and rss1 is not None else None
    return reports, cpu, rss


def run_load_test(
    sessions: int = 20,
    duration_s: float = 60.0,
    browsers: int = 3,
    think_s: tuple[float, float] = (0.5, 1.5),
    seed: int = 1,
    app_dir: Path | None = None,
) -> LoadReport:
    """Start the app, run ``sessions`` sessions (``browsers`` of them in Chromium) for ``duration_s``, and report."""
    from willans_core import load_vehicle

    bs = _browser_support()
    vehicles = [load_vehicle(v) for v in session_vehicles(sessions)]
    browsers = min(browsers, sessions)
    with bs.running_app(app_dir=app_dir or bs.ROOT) as server, ThreadPoolExecutor(max_workers=1) as pool:
        # Its own thread and event loop: the caller may already run one (Playwright's sync API does).
        reports, cpu, rss = pool.submit(
            asyncio.run, _run(server.url, server.process.pid, vehicles, browsers, duration_s, think_s, seed)
        ).result(timeout=duration_s + 20 * WAIT_S)
        log = server.log()
    errors = [e for r in reports for e in r.errors]
    if "Traceback" in log:
        errors.append("server log has a traceback: " + log[log.index("Traceback") :][:500])
    protocol = [r for r in reports if r.kind == "protocol"]
    in_browser = [r for r in reports if r.kind == "browser"]
    return LoadReport(
        sessions=sessions,
        browsers=browsers,
        duration_s=duration_s,
        think_s=tuple(think_s),
        errors=errors,
        leaks=[r.vehicle_id for r in reports if r.leaked],
        server=Stats.of([x for r in protocol for x in r.slider_s + r.autofit_s]),
        server_slider=Stats.of([x for r in protocol for x in r.slider_s]),
        server_autofit=Stats.of([x for r in protocol for x in r.autofit_s]),
        browser=Stats.of([x for r in in_browser for x in r.slider_s + r.autofit_s]),
        server_cpu_s=cpu,
        server_rss_mb=rss,
        per_session=[
            {
                "vehicle": r.vehicle_id,
                "kind": r.kind,
                "interactions": r.interactions,
                "errors": len(r.errors),
                "slider_s": r.slider_s,
                "autofit_s": r.autofit_s,
            }
            for r in reports
        ],
    )


def panel_value_cpu(app_dir: Path | None = None, values: int = 40, vehicle_id: str = "bmw-i3-2017") -> dict:
    """Server CPU per Tune panel value, over the protocol (no browser on this machine in the figure).

    One protocol session opens the Tune page, then sends ``values`` panel values (ME moved 0.1 % at a
    time, as a slider drag does) one after another, each waiting for its run to finish. The streamlit
    process's CPU time (``/proc``, user + system, every thread) over all of them, divided by their
    number, is the CPU per value; the wall times are the server-side latencies. A tree whose page has
    no panel (the old server-side sliders) is reported as such (``None``).
    """
    bs = _browser_support()

    async def drive(url: str, pid: int) -> dict:
        session = ProtocolSession(url, "Tune", f"vehicle={vehicle_id}")
        await session.connect()
        try:
            await session.rerun(first=True)
            await session.rerun()  # the first run's one-off work (imports, caches) is not an interaction
            if PANEL_KEY not in session.widgets:
                return {"cpu_per_value_s": None, "wall_s": [], "fragment": None}
            panel = session.widget(PANEL_KEY)
            fragment = session.fragments[PANEL_KEY]
            params = _panel_params(panel)
            me = round(100 * params["marginal_efficiency"], 1)
            walls = []
            cpu0 = _process_cpu_s(pid)
            for k in range(values):
                params["marginal_efficiency"] = round((me + (0.1 if k % 10 < 5 else -0.1) * (k % 5 + 1)) / 100, 6)
                state = _panel_state(panel.id, f"cpu:{k + 1}", params, [])
                walls.append(await session.rerun([state], fragment_id=fragment))
                if session.exceptions:
                    raise RuntimeError(session.exceptions[0][:300])
            await asyncio.sleep(0.3)  # what the last run sent is written out
            cpu1 = _process_cpu_s(pid)
            per = (cpu1 - cpu0) / values if cpu0 is not None and cpu1 is not None else None
            return {"cpu_per_value_s": per, "wall_s": walls, "fragment": bool(fragment)}
        finally:
            await session.close()

    with bs.running_app(app_dir=app_dir or bs.ROOT) as server, ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(asyncio.run, drive(server.url, server.process.pid)).result(timeout=20 * WAIT_S)


def cold_start_s(app_dir: Path | None = None) -> float:
    """Seconds from ``streamlit run app.py`` to the Tune page's first drawn chart in Chromium."""
    bs = _browser_support()
    started = time.perf_counter()
    with bs.running_app(app_dir=app_dir or bs.ROOT) as server, bs.chromium_browser() as browser:
        context = bs.new_context(browser)
        page = context.new_page()
        bs.open_page(page, server, "Tune")
        elapsed = time.perf_counter() - started
        context.close()
    return elapsed


def format_report(report: LoadReport) -> str:
    n_protocol = report.sessions - report.browsers
    per_interaction = (
        f", {1000 * report.server_cpu_s / report.interactions:.0f} ms server CPU per interaction"
        if report.server_cpu_s is not None and report.interactions
        else ""
    )
    lines = [
        f"load test: {report.sessions} sessions ({n_protocol} over Streamlit's websocket protocol, {report.browsers} in "
        f"Chromium) for {report.duration_s:.0f} s, each on its own vehicle's Tune page, "
        f"{report.think_s[0]:g}-{report.think_s[1]:g} s between interactions",
        f"  interactions {report.interactions} ({report.interactions / report.duration_s:.1f} per second), "
        f"errors {len(report.errors)}, state leaks {len(report.leaks)}",
        f"  server-side interaction latency (protocol sessions): {report.server.text()}",
        f"    panel values (drags, releases): {report.server_slider.text()}",
        f"    Auto-fit:        {report.server_autofit.text()}",
        f"  in Chromium on this machine (drawing included): {report.browser.text()}",
    ]
    if report.server_cpu_s is not None:
        lines.append(
            f"  streamlit process CPU during the run: {report.server_cpu_s:.1f} s of {report.duration_s:.0f} s "
            f"({report.server_cpu_s / report.duration_s:.2f} cores){per_interaction}"
        )
    if report.server_rss_mb is not None:
        lines.append(
            f"  streamlit process memory (RSS): {report.server_rss_mb[0]:.0f} MB when the clock started, "
            f"{report.server_rss_mb[1]:.0f} MB at the end"
        )
    if hasattr(os, "getloadavg"):
        lines.append(f"  machine load average at the end (1 min): {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    lines += [f"  error: {e}" for e in report.errors[:10]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/load_test.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=20, help="simultaneous sessions (1-40, default 20)")
    parser.add_argument("--browsers", type=int, default=3, help="how many of them in Chromium (0-5, default 3)")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of interactions (1-600, default 60)")
    parser.add_argument(
        "--think",
        type=float,
        nargs=2,
        default=(0.5, 1.5),
        metavar=("MIN", "MAX"),
        help="pause between interactions [s]",
    )
    parser.add_argument("--seed", type=int, default=1, help="seed of the pauses and slider moves")
    parser.add_argument("--json", type=Path, help="also write the report as JSON to this path")
    args = parser.parse_args(argv)
    if not 1 <= args.sessions <= 40:
        parser.error(f"--sessions {args.sessions} is out of range; allowed 1 to 40")
    if not 0 <= args.browsers <= min(5, args.sessions):
        parser.error(f"--browsers {args.browsers} is out of range; allowed 0 to {min(5, args.sessions)}")
    if not 1 <= args.duration <= 600:
        parser.error(f"--duration {args.duration:g} is out of range; allowed 1 to 600 s")
    if not 0 <= args.think[0] <= args.think[1] <= 30:
        parser.error(f"--think {args.think[0]:g} {args.think[1]:g}: allowed 0 <= MIN <= MAX <= 30")
    report = run_load_test(args.sessions, args.duration, args.browsers, tuple(args.think), args.seed)
    print(format_report(report))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(asdict(report), indent=2))
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
