"""Tune-page cases for benchmarks/bench.py: in-browser redraw, server cost, bytes, start-up, navigation.

One measurement run starts ``streamlit run app.py`` on a free local port (loopback only), drives it
with the system Chromium through Playwright, and gives every case below its samples:

- ``tune_key_to_redrawn``: ME slider key press -> every Tune chart redrawn and a frame painted. With the
  in-browser panel the panel itself times it (from the key event's time stamp to the animation frame
  after the last ``Plotly.react``); on the old server-side page, from the key event to the rerun done.
- ``tune_server_cpu``: server CPU time (``/proc/<pid>/stat``, user + system) per slider step that
  reaches the server, from the key press until the URL shows the new value and the app is idle.
- ``tune_ws_bytes``: websocket bytes (both directions) per slider step, in the notes.
- ``tune_cold_start``: ``streamlit run`` -> the Tune page's first chart drawn.
- ``nav_first_chart``: a sidebar click from Tune to each page with charts -> that page's first chart.

Run on its own, against this checkout or another one (for before/after figures)::

    python benchmarks/tune_cases.py                      # this checkout
    python benchmarks/tune_cases.py --app-dir /tmp/old   # another checkout of the app
    python benchmarks/tune_cases.py --steps 30 --json artifacts/tune.json

Left out (with a line saying so) where Chromium is missing or ``WILLANS_BENCH_NO_BROWSER`` is set.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from tests import browser_support as bs  # noqa: E402

PANEL = 'iframe[src*="willans_tune"]'
ME_SLIDER_NAME = "marginal efficiency ME [%]"
VIEWPORT = {"width": 1366, "height": 768}
#: Pages whose first chart is timed after a click in the sidebar menu (label -> its title).
NAV_PAGES = ("Plots", "Validate", "Compare", "Fleet", "Vehicle & cycle", "Tune")

_FIRST_CHART = """() => {
  const f = document.querySelector('iframe[src*="willans_tune"]');
  if (f && f.contentWindow && f.contentWindow.willansTune && f.contentWindow.willansTune.lastRender) return true;
  return !!document.querySelector('[data-testid="stMain"] [data-testid="stPlotlyChart"] .js-plotly-plot svg.main-svg');
}"""
_IDLE = """() => {
  const app = document.querySelector('[data-testid="stApp"]');
  const state = app && app.getAttribute('data-test-script-state');
  return state !== 'running' && !document.querySelector('[data-stale="true"]');
}"""


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _url_me(page) -> float | None:
    query = urllib.parse.parse_qs(urllib.parse.urlparse(page.url).query)
    return float(query["me"][0]) if "me" in query else None


def _panel_frame(page):
    for frame in page.frames:
        if "willans_tune" in frame.url:
            return frame
    return None


def measure(app_dir: Path = REPO_ROOT, steps: int = 20) -> dict:
    """Every figure of this module from one server and one browser; samples in seconds, bytes in bytes."""
    out = {"key_to_redrawn_s": [], "server_cpu_s": [], "ws_bytes": [], "cold_start_s": None, "nav_s": {}}
    with bs.chromium_browser() as browser, tempfile.TemporaryDirectory(prefix="willans-tune-bench-") as tmp:
        context = browser.new_context(viewport=VIEWPORT)
        page = context.new_page()
        received = {"bytes": 0}

        def on_ws(ws):
            ws.on("framereceived", lambda payload: received.__setitem__("bytes", received["bytes"] + len(payload)))
            ws.on("framesent", lambda payload: received.__setitem__("bytes", received["bytes"] + len(payload)))

        page.on("websocket", on_ws)
        t0 = time.monotonic()
        with bs.running_app(Path(tmp), app_dir=app_dir, timeout=120) as server:
            page.goto(f"{server.url}/Tune", wait_until="domcontentloaded")
            page.wait_for_function(_FIRST_CHART, timeout=120_000, polling="raf")
            out["cold_start_s"] = time.monotonic() - t0
            page.wait_for_function(_IDLE, timeout=60_000)
            bs.wait_for_quiet_dom(page, timeout=60_000)
            frame = _panel_frame(page)
            out["kind"] = "in-browser panel" if frame else "server-side page"
            if frame:
                slider = frame.get_by_role("slider", name=ME_SLIDER_NAME)
            else:
                slider = page.get_by_role("slider", name=ME_SLIDER_NAME)
                page.evaluate(
                    "() => document.addEventListener('keydown', (e) => { window.__keyAt = e.timeStamp; }, true)"
                )
            slider.focus()
            pid = server.process.pid
            for i in range(steps):
                key = "ArrowLeft" if (i // 5) % 2 == 0 else "ArrowRight"
                before_me = _url_me(page)
                received["bytes"] = 0
                cpu0 = _cpu_s(pid)
                if frame:
                    n = frame.evaluate("() => window.willansTune.renders")
                    slider.press(key)
                    frame.wait_for_function(
                        f"() => window.willansTune.lastRender && window.willansTune.lastRender.n > {n}", polling="raf"
                    )
                    out["key_to_redrawn_s"].append(frame.evaluate("() => window.willansTune.lastRender.ms") / 1000)
                else:  # the server-side page: redrawn once the sidebar shows the slider's new value and the run is over
                    slider.press(key)
                    wanted = slider.get_attribute("aria-valuetext")
                    page.wait_for_function(
                        "(text) => (document.querySelector('[data-testid=\"stSidebar\"]')?.innerText || '')"
                        ".includes(text)",
                        arg=f"ME {wanted} %",
                        timeout=60_000,
                        polling="raf",
                    )
                    page.wait_for_function(_IDLE, timeout=60_000, polling="raf")
                    out["key_to_redrawn_s"].append(page.evaluate("() => performance.now() - window.__keyAt") / 1000)
                # The step reached the server: the URL shows a new value and the rerun is over.
                page.wait_for_function(
                    "(before) => { const q = new URLSearchParams(location.search); return q.get('me') !== null && "
                    "Number(q.get('me')) !== before; }",
                    arg=before_me,
                    timeout=60_000,
                )
                page.wait_for_function(_IDLE, timeout=60_000)
                bs.wait_for_quiet_dom(page, quiet_ms=150, timeout=60_000)
                out["server_cpu_s"].append(_cpu_s(pid) - cpu0)
                out["ws_bytes"].append(received["bytes"])
            # Navigation: a click in the sidebar menu -> the page's first chart.
            for label in NAV_PAGES:
                link = page.locator(bs.MENU_LINKS, has_text=label).first
                start = time.monotonic()
                link.click()
                page.wait_for_function(
                    "(title) => { const h = document.querySelector('[data-testid=\"stMain\"] h1'); "
                    "return h && h.innerText.trim().startsWith(title); }",
                    arg=label.split(" ")[0],
                    timeout=60_000,
                    polling="raf",
                )
                page.wait_for_function(_FIRST_CHART, timeout=60_000, polling="raf")
                out["nav_s"][label] = time.monotonic() - start
                page.wait_for_function(_IDLE, timeout=60_000)
        context.close()
    return out


def summary(result: dict) -> str:
    def stats(xs, scale, unit):
        if not xs:
            return "no samples"
        q = statistics.quantiles(xs, n=10) if len(xs) >= 2 else [xs[0]] * 9
        return f"median {statistics.median(xs) * scale:.1f} {unit}, p90 {q[8] * scale:.1f} {unit} (n={len(xs)})"

    load = os.getloadavg()[0]
    lines = [
        f"Tune page ({result.get('kind')}), load average {load:.1f} on {os.cpu_count()} cores",
        f"  key press -> every chart redrawn: {stats(result['key_to_redrawn_s'], 1000, 'ms')}   (target median ≤ 100 ms, p90 ≤ 200 ms)",
        f"  server CPU per step that reaches the server: {stats(result['server_cpu_s'], 1000, 'ms')}   (target ≤ 30 ms)",
        f"  websocket bytes per step: {stats(result['ws_bytes'], 1 / 1000, 'KB')}   (target ≤ 10 KB)",
        f"  streamlit run -> Tune's first chart: {result['cold_start_s']:.2f} s   (target ≤ 4 s)",
        "  navigation -> first chart: "
        + ", ".join(f"{k} {v:.2f} s" for k, v in result["nav_s"].items())
        + "   (target ≤ 1.5 s)",
    ]
    return "\n".join(lines)


# ---- benchmarks/bench.py registration -------------------------------------------------------------------------------

_RESULT: dict = {}


def _run(settings) -> dict:
    if "result" not in _RESULT:
        from benchmarks.ui_cases import _code_root  # bench.py --root / --baseline: the tree to measure

        _RESULT["result"] = measure(app_dir=_code_root(), steps=8 if settings.quick else 20)
    return _RESULT["result"]


def _notes(_result) -> list[str]:
    return summary(_RESULT["result"]).splitlines() if "result" in _RESULT else []


def _protocol_cpu(settings) -> dict:
    """Server CPU per panel value over the protocol, one figure per round of values (no browser); wall: the
    round's median server-side latency."""
    import statistics

    from benchmarks.bench import CaseSkipped
    from benchmarks.load_test import panel_value_cpu
    from benchmarks.ui_cases import _code_root

    cpu, wall = [], []
    for _ in range(2 if settings.quick else 3):
        result = panel_value_cpu(_code_root(), values=20 if settings.quick else 40)
        if result["cpu_per_value_s"] is None:
            raise CaseSkipped("this tree's Tune page has no in-browser panel to send values to")
        cpu.append(result["cpu_per_value_s"])
        wall.append(statistics.median(result["wall_s"]))
    return {"cpu": cpu, "wall": wall, "notes": [f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"]}


def register(cases):
    from benchmarks.bench import Case

    cases.append(
        Case(
            "tune_server_cpu_protocol",
            collect=_protocol_cpu,
            target_s=0.030,
            unit="ms",
            description="Tune: server CPU per panel value sent over Streamlit's protocol (40 values a round, no browser)",
            group="tune",
            warmup=0,
        )
    )
    if not shutil.which("chromium") or os.environ.get("WILLANS_BENCH_NO_BROWSER"):
        print("benchmarks/tune_cases.py: browser cases left out (no chromium, or WILLANS_BENCH_NO_BROWSER set)")
        return
    common = {"group": "tune", "warmup": 0}
    cases += [
        Case(
            "tune_key_to_redrawn",
            collect=lambda s: _run(s)["key_to_redrawn_s"],
            target_s=0.100,
            unit="ms",
            description="Tune: ME slider key press -> every Tune chart redrawn (headless Chromium)",
            **common,
        ),
        Case(
            "tune_server_cpu",
            collect=lambda s: _run(s)["server_cpu_s"],
            target_s=0.030,
            unit="ms",
            description="Tune: server CPU per slider step that reaches the server",
            notes=_notes,
            **common,
        ),
        Case(
            "tune_cold_start",
            collect=lambda s: [_run(s)["cold_start_s"]],
            target_s=4.0,
            unit="s",
            description="streamlit run -> the Tune page's first chart drawn",
            **common,
        ),
        Case(
            "nav_first_chart",
            collect=lambda s: list(_run(s)["nav_s"].values()),
            target_s=1.5,
            unit="s",
            description="a sidebar click -> that page's first chart drawn (Plots, Validate, Compare, Fleet, Vehicle, Tune)",
            **common,
        ),
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--app-dir", type=Path, default=REPO_ROOT, help="folder holding app.py (default: this checkout)"
    )
    parser.add_argument("--steps", type=int, default=20, help="slider steps to time (default 20)")
    parser.add_argument("--json", type=Path, help="write the samples to this file")
    args = parser.parse_args(argv)
    if bs.chromium_path() is None:
        print("chromium is not on PATH", file=sys.stderr)
        return 2
    result = measure(args.app_dir.resolve(), args.steps)
    print(summary(result))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
