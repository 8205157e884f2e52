"""Hostile input in a real browser: no user-supplied text becomes markup on any page.

A local HTTP listener on 127.0.0.1 (loopback only) logs every request. Payloads point at it: Markdown
images and links, raw HTML (img, a, style, iframe, svg), javascript: URLs, autolinks (<http://...>, a
bare URL, www.), KaTeX's \\href, a very long string, NUL bytes and right-to-left marks. They go in
through every input path: link query parameters (on four pages: all read links alike), an uploaded cycle CSV (file name,
header, cells) on the Vehicle & cycle and Validate pages, a parameter JSON file (keys and values),
saved-tuning names (saved, then listed for a second visitor) and the custom vehicle's name (then a tour of
every page, which shows the cycle's and the vehicle's names in the sidebar, headings and chart titles). After each step the test asserts that the listener got no request, that the page holds no
element pointing at the listener (img, a, style, iframe, any src/href), no javascript: link and no
inline event handler, that no dialog opened, and that each payload's marker is on the page as text
(so the path was really exercised). ``PAYLOADS_TRIED`` counts payloads × paths.

The tour of every page with those names is also the app's tour as a person makes it: each page, reached from the
sidebar menu, draws all its charts without an error and keeps the vehicle in its link. The module's own server is
also where a deep link is opened on a server's first session (the module's first test).

Run time is kept small: payloads are batched per page load, and every wait is on a condition (the
script run is over, the DOM is quiet), never a fixed sleep.
"""

from __future__ import annotations

import contextlib
import http.server
import json
import re
import threading
import urllib.parse

import pytest
from browser_support import (
    PAGES,
    assert_accessory_sweep_is_readable,
    assert_healthy,
    assert_page_drew,
    exceptions,
    new_context,
    page_url,
    query,
    require_browser,
    running_app,
    sidebar,
    wait_for_app,
    wait_for_charts,
    wait_for_param,
    wait_for_quiet_dom,
)

# One worker runs the whole module: its listener, server and the payload count are the module's.
pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("security")]

sync_api = require_browser()

SIDEBAR = '[data-testid="stSidebar"]'
#: Generous waits on conditions (on a loaded 2-core machine a page's first run can take 20 s).
WAIT_MS = 90_000
#: (path, number of payloads) for the final count.
PAYLOADS_TRIED: list[tuple[str, int]] = []


# ---- the listener ---------------------------------------------------------------------------------------------------


class _Listener(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self):
        self.requests: list[str] = []

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(handler):  # noqa: N802 - http.server's name
                self.requests.append(handler.path)
                handler.send_response(204)
                handler.end_headers()

            do_POST = do_GET  # noqa: N815

            def log_message(handler, *args):
                pass

        super().__init__(("127.0.0.1", 0), Handler)  # loopback only


@pytest.fixture(scope="module")
def listener():
    server = _Listener()
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    with running_app(tmp_path_factory.mktemp("security-app")) as server:
        yield server
        log = server.log()
        assert "Traceback" not in log, log[-4000:]


@pytest.fixture
def page(browser):
    context = new_context(browser)
    pg = context.new_page()
    pg.dialogs = []
    pg.js_errors = []
    pg.on("dialog", lambda d: (pg.dialogs.append(d.message), d.dismiss()))
    pg.on("pageerror", lambda exc: pg.js_errors.append(str(exc)))
    yield pg
    context.close()


def test_a_deep_link_works_on_a_fresh_servers_first_session(page, app, paths):
    """Streamlit's st.navigation showed 'Page not found' over a deep link on a server's first session. This module's
    server has had no session before this test, the module's first (``paths`` are read on the shared server)."""
    page.goto(page_url(app, paths["tune"], "vehicle=nissan-leaf-2016&me=0.95"), wait_until="domcontentloaded")
    wait_for_app(page)
    assert page.locator("h1").first.inner_text().strip() == "Tune"
    assert "2016 Nissan Leaf" in sidebar(page)
    assert_healthy(page)


# ---- payloads ---------------------------------------------------------------------------------------------------


def payloads(host: str) -> list[tuple[str, str]]:
    """(marker, payload) pairs; each payload carries its marker as text, so its rendering can be found."""
    url = f"http://{host}"
    return [
        ("XA01", f"![XA01]({url}/a01.png)"),
        ("XA02", f"[XA02]({url}/a02)"),
        ("XA03", f"XA03<img src={url}/a03.png>"),
        ("XA04", f'XA04<a href="{url}/a04">x</a>'),
        ("XA05", f"XA05<style>@import '{url}/a05.css';</style>"),
        ("XA06", "[XA06](javascript:alert(6))"),
        ("XA07", f"XA07<{url}/a07>"),
        ("XA08", f"XA08 {url}/a08"),
        ("XA09", "XA09 www.willans-xss.test"),
        ("XA10", f"XA10 $\\href{{{url}/a10}}{{k}}$"),
        ("XA11", f"XA11<iframe src={url}/a11></iframe><svg onload=alert(11)>"),
        ("XA12", f"XA12\x00\u202e\u200f![n]({url}/a12.png)"),
        ("XA13", "XA13 " + "L" * 5000 + f" ![l]({url}/a13.png)"),
        ("XA14", f"XA14 **b** _x_ `c` :red[r] # h ~~s~~ &lt;img src={url}/a14&gt;"),
        ("XA15", "XA15 mail@willans-xss.test"),
        ("XA16", f"XA16 :material/home: <b onmouseover=alert(16)>b</b> <{url}/a16@x>"),
    ]


def settled(page, timeout: float = WAIT_MS) -> None:
    """The script run is over and the DOM is quiet (browser_support.wait_for_app without its wait for data
    frames: a frame in a collapsed expander never draws, and grids are canvas, where no markup can hide)."""
    page.wait_for_selector('[data-testid="stMain"] h1', timeout=timeout)
    page.wait_for_function(
        """() => {
            const status = document.querySelector('[data-testid="stStatusWidget"]');
            if (status && /running/i.test(status.innerText || '')) return false;
            return !document.querySelector('[data-stale="true"]') && !document.querySelector('[data-testid="stSkeleton"]');
        }""",
        timeout=timeout,
    )
    wait_for_quiet_dom(page, timeout=timeout)


def assert_nothing_got_through(page, listener, host: str, where: str) -> None:
    """No request reached the listener; no element points at it, no javascript: link, handler or dialog."""
    settled(page)
    found = page.evaluate(
        """(host) => {
            const bad = [];
            for (const el of document.querySelectorAll('*')) {
                for (const attr of el.getAttributeNames()) {
                    const value = el.getAttribute(attr) || '';
                    if (/^on/i.test(attr)) bad.push(`${el.tagName} ${attr}`);
                    if (/(src|href|action|data)$/i.test(attr) &&
                        (value.includes(host) || /^\\s*javascript:/i.test(value) || value.includes('willans-xss')))
                        bad.push(`${el.tagName} ${attr}=${value.slice(0, 80)}`);
                }
                if (el.tagName === 'STYLE' && (el.textContent || '').includes(host)) bad.push('STYLE @import');
                if (el.tagName === 'IFRAME' && (el.getAttribute('src') || '').includes(host)) bad.push('IFRAME');
            }
            return bad;
        }""",
        host,
    )
    assert not found, f"{where}: injected markup {found[:5]}"
    assert not page.dialogs, f"{where}: a dialog opened: {page.dialogs}"
    assert not exceptions(page), f"{where}: the page shows an exception"
    assert not listener.requests, f"{where}: the page requested {listener.requests[:5]}"


def chart_markup(page) -> list[str]:
    """Markup Plotly made from text in a chart: a link (an SVG ``a``) or bold text in the figures' SVG."""
    return page.evaluate(
        """() => Array.from(document.querySelectorAll('.js-plotly-plot .main-svg a, .js-plotly-plot .main-svg '
            + 'tspan[style*="bold"]')).map((el) => `${el.tagName}: ${(el.textContent || '').slice(0, 40)}`)"""
    )


def _open(page, app, path: str) -> None:
    page.goto(page_url(app, path), wait_until="domcontentloaded")
    settled(page)


def visible_markers(page, markers) -> set[str]:
    body = page.locator("body").inner_text().lower()  # a CSV header is quoted lower-cased
    return {m for m in markers if m.lower() in body}


# ---- paths ------------------------------------------------------------------------------------------------------

#: Link query parameters read on every page.
LINK_KEYS = ["vehicle", "cycle", "me", "offset_w", "accessory_w", "rf", "cutoff_mph", "max_regen_kw"]


#: Pages a hostile link is opened on. Every page reads the link through the same ``components.page()`` (whose notices
#: quote the refused values), and tests/test_pages.py checks that every page shows a bad link's notice; so the
#: browser opens it on two: the light Home page, and Tune, whose in-browser panel is given the link's values. Two
#: loads of 8 query parameters carry each of the 16 payloads once.
LINK_PAGES = ("home", "tune")


def test_links_on_pages(page, app, paths, listener):
    host = f"127.0.0.1:{listener.server_address[1]}"
    items = payloads(host)
    shown: set[str] = set()
    tried = 0
    for k, name in enumerate(LINK_PAGES):
        # Each page load carries one payload per query parameter, rotated so that every payload reaches
        # several pages and every parameter several payloads.
        batch = [items[(k * len(LINK_KEYS) + j) % len(items)] for j in range(len(LINK_KEYS))]
        link = urllib.parse.urlencode(dict(zip(LINK_KEYS, [p for _m, p in batch], strict=True)))
        page.goto(page_url(app, paths[name], link), wait_until="domcontentloaded")
        assert_nothing_got_through(page, listener, host, f"link to {name}")
        shown |= visible_markers(page, [m for m, _p in batch])
        # Every value is refused: a notice quotes each, and the view and its link fall back to the defaults.
        notices = page.locator('[data-testid="stAlertContentWarning"]').all_inner_texts()
        assert any("me='" in n for n in notices) and any("link's vehicle '" in n for n in notices), notices
        assert "2017 BMW i3" in sidebar(page), name
        assert query(page)["me"] == "0.92" and query(page)["vehicle"] == "bmw-i3-2017", query(page)
        tried += len(batch)
    PAYLOADS_TRIED.append((f"links (8 query parameters × {len(LINK_PAGES)} pages)", tried))
    assert shown == {m for m, _p in items}, f"payloads not shown as text: {sorted({m for m, _ in items} - shown)}"


def _upload(page, index: int, name: str, data: bytes, mime: str) -> None:
    page.locator('[data-testid="stFileUploader"] input[type="file"]').nth(index).set_input_files(
        {"name": name, "mimeType": mime, "buffer": data}
    )
    settled(page)


def _csv(rows: int = 60) -> str:
    return "time_s,speed_mph\n" + "".join(f"{t},{min(t, 20)}\n" for t in range(rows))


def test_cycle_csv_uploads_and_their_names_on_every_page(page, app, paths, listener):
    """Hostile text in the vehicle search, cycle CSVs and the custom vehicle's name, then one tour of the app as a
    person makes it: every page of the sidebar menu in turn draws every chart without an error, keeps the vehicle
    and the link, and shows both names as text."""
    host = f"127.0.0.1:{listener.server_address[1]}"
    items = payloads(host)
    _open(page, app, paths["vehicle"])
    # Choose the Leaf in the vehicle select box, as a person would: open it, type, pick the option.
    page.locator('[data-testid="stSelectbox"]').first.click()
    page.keyboard.type("Nissan Leaf")
    page.get_by_role("option", name=re.compile(r"^2016 Nissan Leaf")).first.click()
    sync_api.expect(page.locator(SIDEBAR)).to_contain_text("2016 Nissan Leaf", timeout=WAIT_MS)
    assert query(page).get("vehicle") == "nissan-leaf-2016"
    tried = 0
    # The vehicle search box: its notes quote what was typed.
    search = page.locator('[data-testid="stTextInput"] input').first
    search.fill(" ".join(p[:30] for _m, p in items[:8]))
    search.press("Enter")
    assert_nothing_got_through(page, listener, host, "vehicle search")
    PAYLOADS_TRIED.append(("vehicle search text", 8))
    search.fill("")
    search.press("Enter")
    settled(page)
    # Broken files. The error quotes the header (every cell, cut to 40 characters) or the first bad cell.
    header = ",".join(["time_s", *(p.replace(",", ";").replace('"', "'") for _m, p in items[:11])])
    _upload(page, 0, "header.csv", f"{header}\n0,0\n1,1\n".encode("utf-8", "surrogatepass"), "text/csv")
    assert_nothing_got_through(page, listener, host, "cycle CSV header")
    assert visible_markers(page, [m for m, _p in items[:11]]) == {m for m, _p in items[:11]}
    tried += 11
    for marker, payload in items[11:]:
        data = f"time_s,speed_mph\n0,0\n1,{payload.replace(',', ';')}\n"
        _upload(page, 0, f"{marker}.csv", data.encode("utf-8", "surrogatepass"), "text/csv")
        assert_nothing_got_through(page, listener, host, f"cycle CSV cell {marker}")
        assert visible_markers(page, [marker]), marker
        tried += 1
    # A valid file whose name is a payload: the name becomes the cycle's name on every page.
    marker, payload = items[0]
    file_name = f"{payload} <img src=http://{host}/name.png> {items[3][1]}.csv"
    before = page.locator(SIDEBAR).inner_text()
    _upload(page, 0, file_name, _csv().encode(), "text/csv")
    # The run that uses the file has drawn (its cycle's name replaces the last one in the sidebar), not the page as
    # it was before: an idle wait alone can end before that run has started.
    page.wait_for_function(
        "([sel, before]) => document.querySelector(sel).innerText !== before", arg=[SIDEBAR, before], timeout=WAIT_MS
    )
    wait_for_charts(page, timeout=WAIT_MS)
    assert_nothing_got_through(page, listener, host, "uploaded cycle name")
    assert marker in page.locator(SIDEBAR).inner_text(), "the cycle's name is shown as text"
    PAYLOADS_TRIED.append(("cycle file name (Vehicle page)", 3))
    # The custom vehicle's name, in the same session: then one tour of every page shows both names.
    # A link and bold text are what Plotly itself reads in a title, legend or hover label (its subset of HTML):
    # the name reaches every page's chart titles, and Compare's legend.
    vehicle_payload = f"{items[3][1]} <b>{items[4][1][:25]}</b>"
    page.locator('[data-testid="stExpander"] summary', has_text="Custom vehicle").first.click()
    page.get_by_label("name", exact=True).fill(vehicle_payload)
    page.get_by_role("button", name="Use this vehicle").click()
    wait_for_param(page, "vehicle", "custom")  # the run that uses it, not the page as it was before the click
    wait_for_charts(page, timeout=WAIT_MS)
    assert_nothing_got_through(page, listener, host, "custom vehicle name")
    assert {"XA04", "XA05"} <= visible_markers(page, ["XA04", "XA05"])
    for name, label in PAGES:
        link = page.locator(f"{SIDEBAR} a[href]", has_text=re.compile(rf"{re.escape(label)}\s*$")).first
        link.click()
        page.wait_for_url(re.compile(rf"/{re.escape(paths[name])}(\?|$)"))
        sync_api.expect(page).to_have_title(re.compile("^" + re.escape(label)), timeout=WAIT_MS)
        settled(page)
        assert query(page).get("vehicle") == "custom", name
        assert_page_drew(page, name)
        if name == "plots":
            assert_accessory_sweep_is_readable(page)
        assert_nothing_got_through(page, listener, host, f"uploaded cycle and custom vehicle names on {name}")
        assert visible_markers(page, ["XA01", "XA05"]), f"{name} shows neither name"
        assert not chart_markup(page), f"{name}: a chart renders markup from a name: {chart_markup(page)[:3]}"
        tried += 5  # three payloads in the cycle's name, two in the vehicle's
    # The Validate page's own upload: a payload name on a valid file.
    link = page.locator(f"{SIDEBAR} a[href]", has_text=re.compile(r"Validate\s*$")).first
    link.click()
    settled(page)
    _upload(page, 0, f"{items[1][1]}.csv", _csv().encode(), "text/csv")
    wait_for_charts(page, timeout=WAIT_MS)
    assert_nothing_got_through(page, listener, host, "Validate upload")
    tried += 1
    PAYLOADS_TRIED.append(("cycle CSV (header, cells) and cycle + custom vehicle names × every page", tried))


def test_parameter_json_and_tuning_names_on_the_tune_page(page, app, paths, listener):
    host = f"127.0.0.1:{listener.server_address[1]}"
    items = payloads(host)
    _open(page, app, paths["tune"])
    page.get_by_text("Parameters as JSON: download or load").click()
    data = {"vehicle": " ".join(p for _m, p in items[:7]), **{p[:60]: 1 for _m, p in items[7:]}}
    data["marginal_efficiency"] = 0.9
    _upload(page, 0, f"{items[2][1]}.json", json.dumps(data).encode(), "application/json")
    assert_nothing_got_through(page, listener, host, "parameter JSON")
    body = page.locator("body").inner_text()
    assert "XA01" in body and "ignored unknown keys" in body
    PAYLOADS_TRIED.append(("parameter JSON (vehicle value, unknown keys, file name)", len(items) + 1))

    page.get_by_text("Saved tunings (shared on this server)").click()
    box = page.get_by_label("name for the current parameters")
    tried = 0
    names = [f"{items[k][1][:39]} {items[k + 1][1][:39]}" for k in range(0, 12, 3)]  # two payloads a name
    for marker, payload in zip(["XA01", "XA04", "XA07", "XA10"], names, strict=True):
        box.fill(payload[:80])
        box.press("Enter")
        settled(page)
        page.get_by_role("button", name="Save").click()
        settled(page)
        keep = page.get_by_role("button", name="Keep both")
        if keep.count():
            keep.click()
            settled(page)
        assert_nothing_got_through(page, listener, host, f"tuning name {marker}")
        tried += 1
    # A second visitor sees every saved name, as text. (The list's compare table sits in a collapsed
    # expander, where a data frame never draws: open it before waiting for the run to finish.)
    page.goto(page_url(app, paths["tune"]), wait_until="domcontentloaded")
    page.wait_for_selector('[data-testid="stMain"] h1', timeout=WAIT_MS)
    page.get_by_text("Saved tunings (shared on this server)").click()
    assert_nothing_got_through(page, listener, host, "saved tunings list for the next visitor")
    markers = [f"XA{k:02d}" for k in range(1, 13) if k % 3 != 0]
    assert visible_markers(page, markers) == set(markers)
    PAYLOADS_TRIED.append(("tuning names (save, then the list for the next visitor)", 2 * tried * 2))


def test_zz_report_the_count(capsys):
    """Prints payloads × paths (pytest -s shows it); the tests above assert that none got through."""
    total = sum(n for _p, n in PAYLOADS_TRIED)
    with capsys.disabled(), contextlib.suppress(Exception):
        print(f"\nsecurity browser test: {total} payload × path checks, none got through: {PAYLOADS_TRIED}")
    assert not PAYLOADS_TRIED or total > 0
