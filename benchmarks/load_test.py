"""Load test: many simultaneous browser sessions, each on its own vehicle, moving a slider.

Run from the repository root::

    python benchmarks/load_test.py                       # 10 sessions for 60 s
    python benchmarks/load_test.py --sessions 12 --duration 30 --json artifacts/load.json

It starts ``streamlit run app.py`` on a free local port (loopback only), opens
one headless Chromium with a separate browser context per session (separate
cookies, so separate Streamlit sessions), puts each session on a different
vehicle's Tune page, and presses the marginal-efficiency slider's arrow keys
for the given time. Latency is from the key press to the sidebar showing the
new value (the rerun has finished and the page shows it). At the end every
session checks that it still shows its own vehicle and its own last value: no
state leaks between sessions. Bounded: a fixed number of sessions, a fixed
duration, traffic only to 127.0.0.1.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from tests import browser_support as bs  # noqa: E402
from willans_core import load_vehicle, vehicle_ids  # noqa: E402

# The Tune page's sliders live in its in-browser panel (ui/tune_component), an iframe.
PANEL = 'iframe[src*="willans_tune"]'
ME_SLIDER = "marginal efficiency ME [%]"
SIDEBAR = '[data-testid="stSidebar"]'
STEP_PCT = 0.1  # the ME slider's keyboard step [%]


@dataclass
class SessionReport:
    vehicle_id: str
    interactions: int = 0
    latencies_s: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    leaked: bool = False


@dataclass
class LoadReport:
    sessions: int
    duration_s: float
    interactions: int
    errors: list[str]
    leaks: list[str]
    p50_s: float
    p95_s: float
    max_s: float
    per_session: list[dict]

    @property
    def ok(self) -> bool:
        return not self.errors and not self.leaks and self.interactions > 0


def session_vehicles(n: int) -> list[str]:
    """``n`` different vehicle ids: the thesis vehicles, then catalogue vehicles if there are any."""
    ids = list(vehicle_ids())
    if len(ids) < n:
        try:
            from willans_core.catalogue import catalogue_vehicles
        except ImportError:
            catalogue_vehicles = None
        if catalogue_vehicles is not None:
            ids += [v.vehicle_id for v in catalogue_vehicles()[: n - len(ids)]]
    if len(ids) < n:
        raise RuntimeError(f"only {len(ids)} different vehicles are available for {n} sessions")
    return ids[:n]


async def _idle(page) -> None:
    """Wait until the script run is over and nothing on the page is stale."""
    await page.wait_for_function(
        """() => {
            const app = document.querySelector('[data-testid="stApp"]');
            const state = app && app.getAttribute('data-test-script-state');
            return state !== 'running' && !document.querySelector('[data-stale="true"]');
        }""",
        timeout=60_000,
    )


async def _session(browser, base_url: str, vehicle_id: str, start, duration_s: float, report: SessionReport) -> None:
    context = await browser.new_context(viewport={"width": 1400, "height": 1100})
    page = await context.new_page()
    vehicle = load_vehicle(vehicle_id)
    value = round(100 * vehicle.preset.marginal_efficiency, 2)
    try:
        await page.goto(f"{base_url}/Tune?vehicle={vehicle_id}", wait_until="domcontentloaded")
        panel = page.frame_locator(PANEL)
        await panel.get_by_role("slider", name=ME_SLIDER).wait_for(state="attached", timeout=60_000)
        await page.wait_for_function(
            "([sel, name]) => (document.querySelector(sel)?.innerText || '').includes(name)",
            arg=[SIDEBAR, vehicle.name],
            timeout=60_000,
        )
        slider = panel.get_by_role("slider", name=ME_SLIDER)
        deadline = await start(duration_s)  # every session is on its page before the clock starts
        direction = 1
        step = 0
        shown = f"{value:.2f}"
        while time.monotonic() < deadline:
            if step and step % 5 == 0:
                direction = -direction
            step += 1
            await slider.focus()
            await _idle(page)  # like a person, act on a page that has finished drawing
            started = time.perf_counter()
            await page.keyboard.press("ArrowRight" if direction > 0 else "ArrowLeft")
            # The slider's own (client-side) value; the server must show exactly this.
            wanted = f"{float(await slider.input_value()):.2f}"
            if wanted == shown:
                direction = -direction
                continue
            try:
                await page.wait_for_function(
                    "([sel, text]) => (document.querySelector(sel)?.innerText || '').includes(text)",
                    arg=[SIDEBAR, f"ME {wanted} %"],
                    timeout=60_000,
                )
            except Exception:  # noqa: BLE001 - say what the page showed instead
                text = (await page.locator(SIDEBAR).inner_text())[-200:]
                report.errors.append(
                    f"{vehicle_id}: the slider shows {wanted} but after 60 s the sidebar says {text!r}"
                )
                break
            await _idle(page)
            report.latencies_s.append(time.perf_counter() - started)
            report.interactions += 1
            shown = wanted
            if await page.locator(bs.EXCEPTION).count():
                report.errors.append(f"{vehicle_id}: {await page.locator(bs.EXCEPTION).first.inner_text()}"[:300])
                break
        value = float(shown)
        text = await page.locator(SIDEBAR).inner_text()
        if vehicle.name not in text or f"ME {value:.2f} %" not in text:
            report.leaked = True
            report.errors.append(
                f"{vehicle_id}: sidebar shows {text[:200]!r}, expected {vehicle.name} at ME {value:.2f} %"
            )
    except Exception as exc:  # noqa: BLE001 - a failed session is reported, not raised
        report.errors.append(f"{vehicle_id}: {type(exc).__name__}: {str(exc)[:300]}")
        await start(duration_s, failed=True)
    finally:
        await context.close()


async def _run(base_url: str, vehicles: list[str], duration_s: float) -> list[SessionReport]:
    from playwright.async_api import async_playwright

    path = bs.chromium_path()
    if path is None:
        raise RuntimeError("chromium is not on PATH; install the chromium package (apt-get install chromium)")
    reports = [SessionReport(vehicle_id=v) for v in vehicles]
    ready = {"count": 0, "deadline": None}
    all_ready = asyncio.Event()

    async def start(duration: float, failed: bool = False) -> float:
        """A barrier: returns the common deadline once every session has loaded (or failed)."""
        ready["count"] += 1
        if ready["count"] == len(vehicles):
            ready["deadline"] = time.monotonic() + duration
            all_ready.set()
        if not failed:
            await all_ready.wait()
        return ready["deadline"] or 0.0

    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=path, headless=True, args=bs.CHROMIUM_ARGS)
        try:
            await asyncio.gather(
                *(_session(browser, base_url, v, start, duration_s, r) for v, r in zip(vehicles, reports, strict=True))
            )
        finally:
            await browser.close()
    return reports


def _percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, round(q / 100 * (len(ordered) - 1))))
    return ordered[index]


def run_load_test(sessions: int = 10, duration_s: float = 60.0) -> LoadReport:
    """Start the app, run ``sessions`` browser sessions for ``duration_s``, and report."""
    vehicles = session_vehicles(sessions)
    with bs.running_app() as server, ThreadPoolExecutor(max_workers=1) as pool:
        # Its own thread and event loop: the caller may already run one (Playwright's sync API does).
        reports = pool.submit(asyncio.run, _run(server.url, vehicles, duration_s)).result()
        log = server.log()
    latencies = [x for r in reports for x in r.latencies_s]
    errors = [e for r in reports for e in r.errors]
    if "Traceback" in log:
        errors.append("server log has a traceback: " + log[log.index("Traceback") :][:500])
    return LoadReport(
        sessions=sessions,
        duration_s=duration_s,
        interactions=len(latencies),
        errors=errors,
        leaks=[r.vehicle_id for r in reports if r.leaked],
        p50_s=statistics.median(latencies) if latencies else float("nan"),
        p95_s=_percentile(latencies, 95),
        max_s=max(latencies) if latencies else float("nan"),
        per_session=[
            {
                "vehicle": r.vehicle_id,
                "interactions": r.interactions,
                "errors": len(r.errors),
                "latencies_s": r.latencies_s,
            }
            for r in reports
        ],
    )


def cold_start_s() -> float:
    """Seconds from ``streamlit run app.py`` to the Tune page's first drawn chart in Chromium."""
    started = time.perf_counter()
    with bs.running_app() as server, bs.chromium_browser() as browser:
        context = bs.new_context(browser)
        page = context.new_page()
        bs.open_page(page, server, "Tune")
        elapsed = time.perf_counter() - started
        context.close()
    return elapsed


def format_report(report: LoadReport) -> str:
    lines = [
        f"load test: {report.sessions} browser sessions for {report.duration_s:.0f} s, each on its own vehicle",
        f"  interactions {report.interactions}, errors {len(report.errors)}, state leaks {len(report.leaks)}",
        f"  slider-to-page latency: p50 {1000 * report.p50_s:.0f} ms, p95 {1000 * report.p95_s:.0f} ms, "
        f"max {1000 * report.max_s:.0f} ms",
    ]
    lines += [f"  error: {e}" for e in report.errors[:10]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/load_test.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=10, help="simultaneous browser sessions (1-20, default 10)")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of slider moves (1-600, default 60)")
    parser.add_argument("--json", type=Path, help="also write the report as JSON to this path")
    args = parser.parse_args(argv)
    if not 1 <= args.sessions <= 20:
        parser.error(f"--sessions {args.sessions} is out of range; allowed 1 to 20")
    if not 1 <= args.duration <= 600:
        parser.error(f"--duration {args.duration:g} is out of range; allowed 1 to 600 s")
    report = run_load_test(args.sessions, args.duration)
    print(format_report(report))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(asdict(report), indent=2))
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
