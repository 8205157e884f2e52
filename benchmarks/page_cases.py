"""Every page's first chart in a fresh browser session, against a one-chart Streamlit app; SVG, ZIP, uncertainty.

Run: ``python benchmarks/page_cases.py [--baseline DIR] [--rounds N]``. One server per tree (this tree, and
``--baseline``, e.g. an export of an earlier commit: ``git archive c061ce6 | tar -x -C /tmp/c061ce6``) and one for
the *floor*: a minimal Streamlit app that draws one Plotly chart and nothing else, Streamlit's own cost of a
first chart on this machine. Every server is warmed first (each page opened once), so the figures are what a new
visitor waits for on a running server. In each round every page of every tree, and the floor, is opened in a
new browser context (a fresh session, an empty browser cache), in an order that rotates each round; the clock
runs from the navigation to the first Plotly chart in the main column (Tune: its panel's first draw). Each figure
is printed with its ratio to the floor's median from the same rounds, and the server's CPU time next to wall.
"<page>, whole page" runs on to the end of the page's runs (a session's first page draws its rest after its first
chart: ui.components.rest_of_page) with every chart in the main column drawn.

From Home, per tree: Home in a fresh session, left idle, then Vehicle & cycle or Compare from the sidebar menu (a
new visitor's usual first step; click → that page's first chart). Exports, per tree: the SVG download of the Plots
page's first chart (click → file saved) and the Report page's ZIP of every figure (click → ZIP offered), each
``--rounds`` times after one untimed run, and Tune's "How sure are we?" (toggle → its first chart drawn), once.
The rounds of both alternate the order of the trees.

Browser cases are heavy: run this once, with nothing else running, and read the ratios, not the absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import textwrap
import time
from contextlib import ExitStack
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from tests import browser_support as bs  # noqa: E402

VIEWPORT = {"width": 1366, "height": 768}
#: Menu label -> URL path of each page with a chart (Home and Report draw none).
PAGES = {
    "Learn": "Learn",
    "Vehicle & cycle": "Vehicle_and_cycle",
    "Tune": "Tune",
    "Plots": "Plots",
    "Validate": "Validate",
    "Compare": "Compare",
    "Fleet": "Fleet",
    "Label & range": "Label_and_range",
}
FIRST_CHART = """() => {
  const f = document.querySelector('iframe[src*="willans_tune"]');
  try {
    if (f && f.contentWindow && f.contentWindow.willansTune && f.contentWindow.willansTune.lastRender) return true;
  } catch (err) {}
  return !!document.querySelector('[data-testid="stMain"] [data-testid="stPlotlyChart"] .js-plotly-plot svg.main-svg');
}"""
#: The run is over, and so is a first page's second run (the rest of it, drawn after its first chart).
IDLE = """() => {
  const app = document.querySelector('[data-testid="stApp"]');
  if (document.querySelector('.st-key-willans_rest_pending')) return false;
  return app && app.getAttribute('data-test-script-state') !== 'running';
}"""
FLOOR_APP = textwrap.dedent(
    """
    import plotly.graph_objects as go
    import streamlit as st

    st.set_page_config(page_title="floor", layout="wide")
    st.title("Floor")
    st.plotly_chart(go.Figure(go.Scatter(x=[0, 1, 2], y=[1, 3, 2])), theme=None)
    """
)


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process and its children [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return sum(int(fields[i]) for i in (11, 12, 13, 14)) / os.sysconf("SC_CLK_TCK")


#: Every Plotly chart in the main column has drawn (Tune: its panel's charts are in its frame, not counted).
ALL_CHARTS = """() => {
  const plots = Array.from(document.querySelectorAll('[data-testid="stMain"] [data-testid="stPlotlyChart"] .js-plotly-plot'));
  return plots.every((p) => p.querySelector('svg.main-svg'));
}"""


def first_chart(browser, server, path: str) -> tuple[float, float, float]:
    """(wall, server CPU, whole page) [s] from navigation to the page's first chart, in a fresh browser context;
    the third: to the end of its runs (a first page's rest included) with every chart drawn."""
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        cpu0, t0 = _cpu_s(server.process.pid), time.monotonic()
        page.goto(f"{server.url}/{path}", wait_until="commit")
        page.wait_for_function(FIRST_CHART, timeout=120_000, polling="raf")
        wall = time.monotonic() - t0
        cpu = _cpu_s(server.process.pid) - cpu0
        page.wait_for_function(f"() => ({IDLE})() && ({ALL_CHARTS})()", timeout=120_000, polling="raf")
        return wall, cpu, time.monotonic() - t0
    finally:
        context.close()


def _open(browser, server, path: str, chart: bool = True):
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    page = context.new_page()
    page.goto(f"{server.url}/{path}", wait_until="commit")
    if chart:  # the Report page draws none
        page.wait_for_function(FIRST_CHART, timeout=120_000, polling="raf")
    page.wait_for_function(IDLE, timeout=120_000)
    bs.wait_for_quiet_dom(page, timeout=60_000)
    return context, page


#: Pages reached from Home by the sidebar menu, a new visitor's usual first step (cases "Home → <page>").
FROM_HOME = ("Vehicle & cycle", "Compare")
#: Home's idle-time loads (``ui.components.PRELOAD_SCRIPT``) are over, or the tree has none.
PRELOADED = """() => !window.__willansPlotlyPreload || ['done', 'failed'].includes(window.__willansPlotlyPreload)"""


def from_home(browser, server, label: str) -> float:
    """Home in a fresh session, left idle, then ``label`` from the sidebar menu -> that page's first chart [s]."""
    context, page = _open(browser, server, "", chart=False)
    try:
        page.wait_for_function(PRELOADED, timeout=120_000)
        link = page.locator('[data-testid="stSidebar"] a[href]', has_text=label).first
        t0 = time.monotonic()
        link.click()
        page.wait_for_function(FIRST_CHART, timeout=120_000, polling="raf")
        return time.monotonic() - t0
    finally:
        context.close()


def svg_download(browser, server) -> float:
    """Click on the first chart's SVG button on Plots -> the file is saved [s]."""
    context, page = _open(browser, server, "Plots")
    try:
        button = page.locator('[data-testid="stMain"] button, [data-testid="stMain"] a').filter(has_text="SVG image")
        t0 = time.monotonic()
        with page.expect_download(timeout=120_000) as info:
            button.first.click()
        info.value.path()  # the whole file is written
        return time.monotonic() - t0
    finally:
        context.close()


def zip_download(browser, server) -> float:
    """Click on Report's "Prepare a ZIP" -> the ZIP's download button is offered [s]."""
    context, page = _open(browser, server, "Report", chart=False)
    try:
        t0 = time.monotonic()
        page.get_by_role("button", name="Prepare a ZIP of all figures (PNG and SVG)").click()
        page.get_by_text("Download the ZIP of all figures", exact=False).first.wait_for(timeout=300_000)
        return time.monotonic() - t0
    finally:
        context.close()


def uncertainty(browser, server) -> float:
    """Toggle Tune's "How sure are we?" on -> its first chart drawn [s] (a new vehicle each time: no warm cache)."""
    context, page = _open(browser, server, "Tune?vehicle=nissan-leaf-2016")
    try:
        before = page.locator('[data-testid="stPlotlyChart"]').count()
        t0 = time.monotonic()
        page.get_by_text("Show the uncertainty from EPA's test-to-test spread", exact=False).first.click()
        page.wait_for_function(
            "(n) => document.querySelectorAll('[data-testid=\"stPlotlyChart\"] svg.main-svg').length > n",
            arg=before,
            timeout=120_000,
            polling="raf",
        )
        return time.monotonic() - t0
    finally:
        context.close()


def measure(trees: dict[str, Path], rounds: int, exports: bool = True) -> dict:
    """Samples per tree and case: {"floor": [(wall, cpu)], tree: {page: [(wall, cpu)], "svg": [...], ...}}."""
    out: dict = {"floor": []}
    with ExitStack() as stack, bs.chromium_browser() as browser:
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="willans-page-bench-")))
        floor_dir = tmp / "floor"
        floor_dir.mkdir()
        (floor_dir / "app.py").write_text(FLOOR_APP, encoding="utf-8")
        floor = stack.enter_context(bs.running_app(tmp / "floor-run", app_dir=floor_dir, timeout=120))
        servers = {
            name: stack.enter_context(bs.running_app(tmp / name, app_dir=d, timeout=180)) for name, d in trees.items()
        }
        first_chart(browser, floor, "")  # warm: every server has run each page once
        for name, server in servers.items():
            out[name] = {label: [] for label in PAGES}
            for path in PAGES.values():
                first_chart(browser, server, path)
        jobs = [("floor", None)] + [(name, label) for name in servers for label in PAGES]
        for r in range(rounds):
            shift = r % len(jobs)
            for name, label in jobs[shift:] + jobs[:shift]:
                if name == "floor":
                    out["floor"].append(first_chart(browser, floor, "")[:2])
                else:
                    wall, cpu, whole = first_chart(browser, servers[name], PAGES[label])
                    out[name][label].append((wall, cpu))
                    out[name].setdefault(f"{label}, whole page", []).append((whole, None))
            print(f"round {r + 1} of {rounds} done", flush=True)
        if exports:
            for r in range(rounds):
                for name in list(servers)[:: 1 if r % 2 == 0 else -1]:
                    for label in FROM_HOME:
                        sample = (from_home(browser, servers[name], label), None)
                        out[name].setdefault(f"Home → {label}", []).append(sample)
            # The SVG and the ZIP: one untimed run per tree first (the ZIP's renderer starts with the Report page,
            # and a first ZIP waited for its Chromium), then ``rounds`` samples, alternating trees. The uncertainty
            # block once per tree: its cache is warm after the first run.
            samples = {"svg": svg_download, "zip": zip_download}
            for name, server in servers.items():
                out[name]["uncertainty"] = _export(uncertainty, browser, server)
                for case, run in samples.items():
                    warm = _export(run, browser, server)  # untimed; an error's first line is kept for the table
                    out[name][case] = [] if isinstance(warm, list) else warm
            for r in range(rounds):
                for name in list(servers)[:: 1 if r % 2 == 0 else -1]:
                    for case, run in samples.items():
                        if isinstance(out[name][case], list):
                            out[name][case] += _export(run, browser, servers[name])
            for name in servers:
                print(f"{name}: " + ", ".join(f"{case} {out[name][case]}" for case in ("uncertainty", *samples)))
    return out


def _export(run, browser, server):
    """[(wall, None)] of one run of an export case, or its error's first line (a tree without the control)."""
    try:
        return [(run(browser, server), None)]
    except Exception as exc:  # reported, the other cases still run
        return str(exc).splitlines()[0][:120]


def table(result: dict) -> str:
    floor = statistics.median(w for w, _c in result["floor"])
    floor_cpu = statistics.median(c for _w, c in result["floor"])
    trees = [k for k in result if k != "floor"]
    head = f"{'case':<30}" + "".join(f"{t + ' wall':>14}{'× floor':>9}{'CPU':>8}" for t in trees)
    lines = [f"floor (one-chart app): median {floor:.2f} s wall, {floor_cpu:.2f} s server CPU", head]
    cases = (
        list(PAGES)
        + [f"{label}, whole page" for label in PAGES]
        + [f"Home → {label}" for label in FROM_HOME]
        + ["svg", "uncertainty", "zip"]
    )
    for case in cases:
        row = f"{case:<30}"
        for t in trees:
            samples = result[t].get(case)
            if isinstance(samples, str) or not samples:
                row += f"{'n/a':>14}{'':>9}{'':>8}"
                continue
            wall = statistics.median(w for w, _c in samples)
            cpus = [c for _w, c in samples if c is not None]
            ratio = f"{wall / floor:.2f}" if case in PAGES else ""
            cpu = f"{statistics.median(cpus):.2f}" if cpus else ""
            row += f"{wall:>12.2f} s{ratio:>9}{cpu:>8}"
        lines.append(row)
    if len(trees) == 2:
        a, b = trees
        lines.append(f"{a} over {b}, median wall per page:")
        for case in cases:
            sa, sb = result[a].get(case), result[b].get(case)
            if isinstance(sa, list) and isinstance(sb, list) and sa and sb:
                ratio = statistics.median(w for w, _ in sa) / statistics.median(w for w, _ in sb)
                lines.append(f"  {case:<30} {ratio:.2f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="a second tree (an export of an earlier commit) side by side")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--no-exports", action="store_true", help="first charts only")
    parser.add_argument("--json", type=Path, help="also write the samples here")
    args = parser.parse_args(argv)
    if bs.chromium_path() is None:
        print("chromium is not on PATH: nothing to measure")
        return 1
    trees = {"this": REPO_ROOT}
    if args.baseline:
        trees["baseline"] = args.baseline.resolve()
    result = measure(trees, args.rounds, exports=not args.no_exports)
    if args.json:
        args.json.write_text(json.dumps(result, indent=1), encoding="utf-8")
    print(table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
