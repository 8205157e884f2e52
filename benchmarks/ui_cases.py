"""Dashboard cases for benchmarks/bench.py: Tune-page rerun, cold start, browser latency, load test.

Each figure has a same-run reference: ``tune_rerun`` against ``bare_rerun`` (the same AppTest
rerun of a page with one slider and nothing else: Streamlit's own floor on this machine), the load
test reports the streamlit process's CPU per interaction next to its latencies.

The browser cases start ``streamlit run app.py`` on a free local port and drive it with Playwright
and the system Chromium; they are left out (with a line saying so) where Chromium is missing or
``WILLANS_BENCH_NO_BROWSER`` is set. ``load_20_sessions`` is the classroom load test of
benchmarks/load_test.py (20 sessions, 3 of them in Chromium, 60 s; 15 s with ``--quick``).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import textwrap
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

TUNE_PAGE = "pages/2_Tune.py"
LOAD_SESSIONS = 20
LOAD_BROWSERS = 3


def _code_root() -> Path:
    """The tree bench.py measures (``--root``), this repository by default."""
    bench = sys.modules.get("benchmarks.bench")
    return getattr(bench, "CODE_ROOT", REPO_ROOT)


def _rerun_stepper(script: Path, key: str, values: list[float]):
    import logging

    from streamlit.testing.v1 import AppTest

    # AppTest runs in bench.py's worker thread, which Streamlit warns has no ScriptRunContext: harmless here.
    logging.getLogger("streamlit.runtime.scriptrunner_utils.script_run_context").setLevel(logging.ERROR)

    at = AppTest.from_file(str(script), default_timeout=120)
    at.run()
    if at.exception:
        raise RuntimeError(at.exception[0].value)
    state = {"i": 0}
    sliders = {s.key for s in at.slider}

    def step():
        state["i"] += 1
        value = values[state["i"] % len(values)]
        if key in sliders:
            at.slider(key=key).set_value(value).run()
        else:  # the Tune page's in-browser panel (ui/tune_component): the value its frontend sends, ME in %
            params = dict(at.session_state["wl_params"])
            tuned = {n: params[n] for n in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction")}
            tuned["marginal_efficiency"] = value / 100
            at.session_state["w_tune"] = {"seq": f"bench:{state['i']}", "params": tuned, "locks": []}
            at.run()
        if at.exception:
            raise RuntimeError(at.exception[0].value)

    return step


def _tune_rerun(settings):
    """Server time of one Tune-page rerun after a slider move (AppTest, no browser)."""
    return _rerun_stepper(_code_root() / TUNE_PAGE, "w_marginal_efficiency_slider", [90.0, 91.0, 92.0, 93.0])


_BARE = {}


def _bare_rerun(settings):
    """The same AppTest rerun on a page holding one slider: what any Streamlit page costs here."""
    folder = Path(tempfile.mkdtemp(prefix="willans-bare-page-"))
    script = folder / "bare.py"
    script.write_text(
        textwrap.dedent(
            """
            import streamlit as st

            value = st.slider("x", 60.0, 100.0, 92.0, 0.1, key="x")
            st.write(value)
            """
        ),
        encoding="utf-8",
    )
    _BARE["folder"] = folder
    return _rerun_stepper(script, "x", [90.0, 91.0, 92.0, 93.0])


def _bare_teardown():
    folder = _BARE.pop("folder", None)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)


def _cold_start(settings):
    from benchmarks.load_test import cold_start_s

    return [cold_start_s(app_dir=_code_root()) for _ in range(1 if settings.quick else 2)]


def _single_session(settings):
    from benchmarks.load_test import run_load_test

    report = run_load_test(1, 10.0 if settings.quick else 20.0, browsers=1, app_dir=_code_root())
    if not report.ok:
        raise RuntimeError("; ".join(report.errors) or "no interactions")
    return [x for s in report.per_session for x in s["slider_s"]]


_LOAD = {}


def _load(settings):
    from benchmarks.load_test import run_load_test

    report = run_load_test(
        LOAD_SESSIONS, 15.0 if settings.quick else 60.0, browsers=LOAD_BROWSERS, app_dir=_code_root()
    )
    _LOAD["report"] = report
    if not report.interactions:
        raise RuntimeError("; ".join(report.errors[:3]) or "no interactions")
    protocol = [x for s in report.per_session if s["kind"] == "protocol" for x in s["slider_s"] + s["autofit_s"]]
    return protocol


def _load_notes(result):
    from benchmarks.load_test import format_report

    report = _LOAD.get("report")
    return format_report(report).splitlines() if report else []


def register(cases):
    from benchmarks.bench import Case

    cases.append(
        Case(
            "bare_rerun",
            setup=_bare_rerun,
            teardown=_bare_teardown,
            unit="ms",
            description="baseline: AppTest rerun of a page with one slider (Streamlit's floor here)",
            group="baseline",
            counted=False,
            min_runs=10,
            budget_s=2.0,
        )
    )
    cases.append(
        Case(
            "tune_rerun",
            setup=_tune_rerun,
            target_s=0.300,
            unit="ms",
            description="Tune page: server time of one rerun after a slider move (AppTest)",
            group="ui",
            min_runs=10,
            budget_s=3.0,
            reference="bare_rerun",
            ratio="cost",
        )
    )
    if not shutil.which("chromium") or os.environ.get("WILLANS_BENCH_NO_BROWSER"):
        print("benchmarks/ui_cases.py: browser cases left out (no chromium, or WILLANS_BENCH_NO_BROWSER set)")
        return
    cases += [
        Case(
            "cold_start",
            collect=_cold_start,
            unit="s",
            description="streamlit run app.py to the Tune page's first drawn chart in Chromium",
            group="ui",
            counted=False,
            timeout_s=600.0,
        ),
        Case(
            "slider_to_chart",
            collect=_single_session,
            unit="ms",
            description="one browser session: slider key press to the page redrawn with the new value",
            group="ui",
            counted=False,
            timeout_s=600.0,
        ),
        Case(
            f"load_{LOAD_SESSIONS}_sessions",
            collect=_load,
            target_s=1.0,
            unit="ms",
            description=f"{LOAD_SESSIONS} simultaneous sessions ({LOAD_BROWSERS} in Chromium), each on its own vehicle: "
            "server-side interaction latency of the protocol sessions (target on the p95)",
            notes=_load_notes,
            group="ui",
            timeout_s=900.0,
            target_stat="p95",
        ),
    ]
