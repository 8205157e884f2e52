"""Pieces every page uses: page setup, the sidebar, charts with their downloads."""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import re
import secrets
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import streamlit as st
from streamlit.errors import StreamlitPageNotFoundError
from streamlit.runtime.scriptrunner import get_script_run_ctx

from ui import export, glossary, renderer, state, text, uploads
from willans_core import AssetError, all_vehicles, cycle_ids, load_cycle
from willans_core.assets import ASSETS_DIR
from willans_core.catalogue import catalogue_ids
from willans_core.params import REGISTRY

#: The server's log (its stderr).
_LOG = logging.getLogger("willans_ev_lab")
if not _LOG.handlers:  # the server's stderr is its log
    _handler = logging.StreamHandler(sys.stderr)
    _handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    _LOG.addHandler(_handler)
    _LOG.setLevel(logging.INFO)


def lock_labels(registry=REGISTRY) -> dict[str, str]:
    """How the sidebar names each tuned parameter of ``registry`` when it is locked."""
    return {p.name: p.label for p in registry if p.tuned}


#: How the sidebar names locked parameters.
LOCK_LABELS = lock_labels()


#: Page-wide CSS. Plotly's toolbar-PNG toasts ("Taking snapshot…", "Snapshot succeeded") are fixed to the top
#: right of the window and outlive a move to another page (the Report page's text sat under them): they go to
#: the header bar instead (left of Streamlit's running widget and menu), on one line, and let clicks through.
PAGE_CSS = """<style>
.plotly-notifier { top: 8px !important; right: 180px !important; max-width: 460px !important;
  pointer-events: none; font-size: 12px !important; }
.plotly-notifier .notifier-note { padding: 4px 10px !important; margin: 0 0 4px 0 !important;
  max-width: 460px !important; white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }
/* The SVG buttons under each chart (an HTML button: the browser saves the chart, see SVG_SCRIPT). */
button.willans-svg { font: inherit; font-size: 0.875rem; line-height: 1.6; padding: 0.25rem 0.75rem;
  min-height: 2.5rem; border-radius: 0.5rem; border: 1px solid rgba(49, 51, 63, 0.2); background: #fff;
  color: inherit; cursor: pointer; white-space: nowrap; }
button.willans-svg:hover { border-color: #ff4b4b; color: #ff4b4b; }
</style>"""

#: Saves a chart as SVG in the browser with Plotly's own downloadImage (the toolbar's camera button, switched to SVG
#: for the one click): no server round trip and no kaleido. A button finds its chart by the chart's key, else as the
#: nearest chart before it. Installed once per window; buttons are plain HTML (``svg_chart_button``).
SVG_SCRIPT = """<script>
(() => {
  if (window.__willansSvg) return;
  window.__willansSvg = true;
  const chartOf = (button) => {
    const key = button.dataset.chart;
    const keyed = key && document.querySelector(".st-key-" + CSS.escape(key) + " .js-plotly-plot");
    if (keyed) return keyed;
    for (let el = button; el; el = el.parentElement) {
      const plot = el.previousElementSibling && el.previousElementSibling.querySelector(".js-plotly-plot");
      if (plot) return plot;
    }
    return null;
  };
  document.addEventListener("click", (event) => {
    const button = event.target.closest && event.target.closest("button.willans-svg");
    if (!button) return;
    const gd = chartOf(button);
    const camera = gd && gd.querySelector('.modebar-btn[data-title^="Download plot"]');
    if (!camera || !gd._context) return;
    const saved = gd._context.toImageButtonOptions || {};
    gd._context.toImageButtonOptions = Object.assign({}, saved, { format: "svg", scale: 1 });
    try { camera.click(); } finally { gd._context.toImageButtonOptions = saved; }
  }, true);
})();
</script>"""


#: The header's menu. With client.toolbarMode = "minimal" Streamlit draws its header toolbar, and with it the
#: running-status widget (the running figure and Stop, data-testid stStatusWidget), only when the app defines
#: a menu item: without one the header stays empty while a page runs, and a user sees no sign of work.
MENU_ITEMS = {
    "About": "**Willans EV Lab**: EPA test data and the bi-directional Willans line method for an electric "
    "vehicle's powertrain. While the server works on a page, the top right of the window shows a running figure "
    "and a Stop button.",
}


def _streamlit_chunk(element: str) -> str | None:
    """The file name of the code Streamlit's web build loads on a session's first ``element`` (``PlotlyChart``,
    ``DataFrame``), or None if its build has not exactly one."""
    found = [p.name for p in (Path(st.__file__).parent / "static" / "static" / "js").glob(f"{element}.*.js")]
    ok = [name for name in found if re.fullmatch(rf"{element}\.[A-Za-z0-9_-]+\.js", name)]
    if len(ok) != 1:
        _LOG.warning("Streamlit's %s code not found once (%s): pages will not load it ahead", element, ok or "none")
        return None
    return ok[0]


#: The container that stands in for the rest of a first page (``rest_of_page``) until it comes. Its class
#: (``st-key-`` and the key) is on the page as soon as the run's output is, before the component's own code loads:
#: tests/browser_support.IDLE_JS and benchmarks/page_cases.py wait while it is there, and so do the idle-time
#: imports below.
REST_KEY = "willans_rest_pending"


_PRELOAD_TEMPLATE = """<script>
(() => {
  const main = document.querySelector('script[src*="static/js/index."]');
  if (!main || window.__willansPlotlyPreload) return;
  window.__willansPlotlyPreload = "waiting";
  // On Tune (pages/2_Tune.py, URL path "Tune") the panel's first draw comes first. The page is told by its URL,
  // not by whether the panel's frame is in the document yet: between script runs it may not be.
  const onTune = () => /\\/Tune$/.test(location.pathname.replace(/\\/+$/, ""));
  const panelDrawn = () => {
    try {
      const panel = document.querySelector('iframe[src*="willans_tune"]');
      const tune = panel && panel.contentWindow && panel.contentWindow.willansTune;
      return !!(tune && tune.lastRender);
    } catch (err) {
      return false;  // the panel cannot be read: wait (the chunk loads on the next page)
    }
  };
  // An element still waiting for its code (a skeleton), or a first page's rest still to come
  // (ui.components.rest_of_page): the page in view is not drawn yet, and these imports would hold up its charts.
  const drawing = () => {
    if (document.querySelector('[data-testid="stMain"] [data-testid="stSkeleton"]')) return "its elements";
    return document.querySelector(".st-key-REST_KEY") ? "the rest of the page" : null;
  };
  const idle = () => {
    const app = document.querySelector('[data-testid="stApp"]');
    if (app && app.getAttribute("data-test-script-state") === "running") return false;
    const waiting = drawing();
    if (waiting) {
      window.__willansPlotlyPreload = "waiting for " + waiting;
      return false;
    }
    return !onTune() || panelDrawn();
  };
  const load = () => {
    window.__willansPlotlyPreload = "loading";
    Promise.all(CHUNKS.map((chunk) => import(new URL(chunk, main.src).href)))
      .then(() => { window.__willansPlotlyPreload = "done"; })
      .catch(() => { window.__willansPlotlyPreload = "failed"; });
  };
  const later = window.requestIdleCallback || ((f) => setTimeout(f, 200));
  const check = () => (idle() ? later(() => (idle() ? load() : check())) : setTimeout(check, 250));
  check();
})();
</script>"""

_PLOTLY_CHUNK = _streamlit_chunk("PlotlyChart")
_TABLE_CHUNK = _streamlit_chunk("DataFrame")
#: Loads Streamlit's Plotly chart code (4.7 MB) and its table code (the grid and Arrow, 1.2 MB) once the page in
#: view has drawn and the browser is idle, so that the first page of a session with a chart or a table (the first
#: page visited after Tune, Home or Report) does not wait for them: Plotly's took 1.3 s; a table cost Compare's
#: first chart 0.4 s (docs/BENCHMARKS.md). The imports are Streamlit's own chunks at the URLs its page would import
#: them from, so the browser runs each once. Tune's panel is waited for: its own first draw comes first. It relies
#: on Streamlit's build (the chunks' names, its index script, ``data-test-script-state``); without them it does
#: nothing.
PRELOAD_SCRIPT = (
    ""
    if _PLOTLY_CHUNK is None
    else _PRELOAD_TEMPLATE.replace(
        "CHUNKS", json.dumps([c for c in (_PLOTLY_CHUNK, _TABLE_CHUNK) if c is not None])
    ).replace("REST_KEY", REST_KEY)
)


def page(title: str, icon: str = ":material/battery_charging_full:", *, live_selection: bool = False):
    """Page config, state from the URL, notices, the sidebar; stops with a clear error if assets are broken.

    Returns the current (vehicle, cycle, params). With ``live_selection`` the sidebar's parameter lines
    are left to the page, which draws them with :func:`selection` into the slot returned as a fourth
    value (the Tune page: its panel's fragment reruns alone and keeps them current).
    """
    st.set_page_config(page_title=f"{title} · Willans EV Lab", page_icon=icon, layout="wide", menu_items=MENU_ITEMS)
    install_error_handler()
    uploads.install()  # the server's upload store bounded per session (once per process)
    st.html(PAGE_CSS)
    st.html(SVG_SCRIPT, unsafe_allow_javascript=True)
    try:
        check_assets()
        state.init()
        state.repair()
        vehicle = state.current_vehicle()
        cycle = state.current_cycle()
        params = state.current_params()
    except AssetError as exc:
        message = str(exc).replace(str(ASSETS_DIR), "assets")
        st.error(f"Willans EV Lab cannot start: {text.plain(message)}. Reinstall or restore the file named above.")
        st.stop()
    state.sync_url()
    for notice in state.pop_notices():
        st.warning(text.plain(notice), icon="⚠️")
    lock_carry_over()
    slot = sidebar(vehicle, cycle, params, live_selection=live_selection)
    return (vehicle, cycle, params, slot) if live_selection else (vehicle, cycle, params)


def _answer_lock_carry(release: bool) -> None:
    if release:
        state.set_locks(set())
    state.set_widget(state.LOCK_CARRY, None)


def lock_carry_over() -> None:
    """Locks kept when the vehicle changed: said, with the way back, until the user answers."""
    carry = state.widget(state.LOCK_CARRY)
    if not carry:
        return
    previous, names = carry
    if set(names) != state.locks():  # changed since: nothing left to answer
        state.set_widget(state.LOCK_CARRY, None)
        return
    locked = ", ".join(LOCK_LABELS.get(n, n) for n in names)
    row = st.container(horizontal=True, gap="small", vertical_alignment="center")
    row.info(
        f"Locks kept from {text.plain(previous)}: {text.plain(locked)}. Auto-fit holds a locked parameter at its current value.",
        icon=":material/lock:",
    )
    row.button("Release the locks", key="w_lock_release", on_click=_answer_lock_carry, args=(True,))
    row.button("Keep them", key="w_lock_keep", on_click=_answer_lock_carry, args=(False,))


@contextlib.contextmanager
def running(label: str, where=None):
    """A visible running state for long work: a status line written before the work starts (a spinner
    appears only after a delay; this shows at once), marked complete when the work ends.

    Yields ``done(text)``, which sets the label the finished status keeps (``label`` if never called).
    An error marks the status as failed and propagates.
    """
    status = (where or st).status(label, state="running", expanded=False)
    final = {"label": label}
    try:
        yield lambda text: final.update(label=text)
    except BaseException:
        status.update(state="error")
        raise
    status.update(label=final["label"], state="complete")


def error_reference(exc: BaseException) -> str:
    """Log ``exc`` with its traceback under a new short reference and return the reference."""
    reference = secrets.token_hex(4)
    _LOG.error("error reference %s: %s", reference, type(exc).__name__, exc_info=exc)
    return reference


def _on_script_error(exc: Exception) -> bool:
    """An uncaught error in a page: a short message with a reference; the details go to the server log only."""
    reference = error_reference(exc)
    st.error(
        f"Something went wrong on this page (reference {text.plain(reference)}). Reload the page, or go back to the "
        "Vehicle & cycle page and pick again; if it happens again, tell the operator the reference."
    )
    return True  # Streamlit shows nothing more (and, with client.showErrorDetails = "none", never a traceback)


def install_error_handler() -> None:
    """Route this run's uncaught errors to ``_on_script_error`` (Streamlit's on_script_error hook)."""
    ctx = get_script_run_ctx()
    if ctx is not None:
        ctx.on_script_error = _on_script_error


#: The pages, in menu order: (file, label, icon). Deep links are the file names without the number.
NAVIGATION = (
    ("app.py", "Home", ":material/home:"),
    ("pages/0_Learn.py", "Learn", ":material/school:"),
    ("pages/1_Vehicle_and_cycle.py", "Vehicle & cycle", ":material/directions_car:"),
    ("pages/2_Tune.py", "Tune", ":material/tune:"),
    ("pages/3_Plots.py", "Plots", ":material/monitoring:"),
    ("pages/4_Validate.py", "Validate", ":material/fact_check:"),
    ("pages/5_Compare.py", "Compare", ":material/compare:"),
    ("pages/7_Fleet.py", "Fleet", ":material/scatter_plot:"),
    ("pages/8_Label_and_range.py", "Label & range", ":material/ev_station:"),
    ("pages/9_Real_world_logs.py", "Real-world logs", ":material/route:"),
    ("pages/6_Report.py", "Report", ":material/description:"),
)


def check_assets() -> None:
    """Load every shipped data file once (cached by the core): a missing or corrupt one raises AssetError naming it."""
    for cycle_id in cycle_ids():
        load_cycle(cycle_id)
    all_vehicles()
    catalogue_ids()


#: The browser side of ``rest_of_page``: it asks for the rest of the page (a trigger, so one rerun) once the first
#: chart in the main column has drawn and the run that drew it is over, one frame later, so the chart is painted
#: first, and marks the document with why (``data-willans-rest``: "chart", or "timeout" after REST_TIMEOUT_MS, for
#: a chart that never draws: the rest of the page still comes). A hidden tab (opened in the background) draws no
#: frames: there it looks every 50 ms (the browser may slow that to once a second) and asks without one. If another
#: run comes first (the user changed an input), that run draws the whole page and this is taken off it.
REST_TIMEOUT_MS = 60_000
_REST_JS = """
export default function (component) {
  const { setTriggerValue } = component;
  let done = false;
  const ask = (why) => {
    if (done) return;
    done = true;
    document.documentElement.dataset.willansRest = why;
    setTriggerValue("drawn", why);
  };
  const main = '[data-testid="stMain"]';
  const drawn = () => !!document.querySelector(main + ' [data-testid="stPlotlyChart"] .js-plotly-plot svg.main-svg');
  const idle = () => {
    const app = document.querySelector('[data-testid="stApp"]');
    return !!app && app.getAttribute("data-test-script-state") === "notRunning";
  };
  const look = () => {
    if (done) return;
    const hidden = document.visibilityState !== "visible";
    if (drawn() && idle()) {
      if (hidden) ask("chart");
      else requestAnimationFrame(() => ask("chart"));
    } else if (hidden) setTimeout(look, 50);
    else requestAnimationFrame(look);
  };
  look();
  const timer = setTimeout(() => ask("timeout"), TIMEOUT);
  return () => { done = true; clearTimeout(timer); };
}
""".replace("TIMEOUT", str(REST_TIMEOUT_MS))
_rest_gate = None


def _drawn(*_args) -> None:
    """The rest of the page was asked for: the rerun that follows draws it (``state.first_run`` is over)."""


def rest_of_page() -> None:
    """Call right after a page's first chart: on a session's first run, the rest of the page waits for it.

    A new visitor's browser has none of Streamlit's chart and table code yet, and loads and runs it on one
    thread: Plotly's (4.7 MB), then each further kind of element (tables, inputs, more charts) on the page.
    Everything sent with the first chart delays it (docs/BENCHMARKS.md: Plots' first chart 1.44 -> 1.08x a
    one-chart app). So the first run of a session stops here; the browser asks for the rest once the chart
    is drawn, and that rerun draws the whole page, with this run's notices again. Every later run (and a
    session without a browser, such as a unit test's) draws the whole page at once.
    """
    global _rest_gate
    if not state.first_run():
        return
    if _rest_gate is None:
        import streamlit.components.v2 as components_v2

        _rest_gate = components_v2.component("willans_rest", html="", js=_REST_JS, isolate_styles=False)
    with st.container(key=REST_KEY):
        st.caption("Drawing the rest of the page…")
        _rest_gate(key="willans_rest", on_drawn_change=_drawn)
    state.show_notices_again()
    st.stop()


def hidden_until_rest(expanded: bool) -> bool:
    """Whether a collapsed expander's content above a page's first chart waits for the rest of the page.

    On a session's first run (``rest_of_page``) content nobody can see yet is left out: a collapsed expander
    is drawn empty, and the rerun that draws the rest fills it. Vehicle & cycle's custom-vehicle form is nine
    inputs and two choices of code and drawing that its first chart waited for. A new session holds no entries
    in it to lose. Later runs, and an expanded one, draw it as always.
    """
    return not expanded and state.first_run()


def sidebar(vehicle, cycle, params, *, live_selection: bool = False):
    """The menu and the current selection; returns the slot of the parameter lines (filled unless ``live_selection``)."""
    with st.sidebar:
        try:
            for path, label, icon in NAVIGATION:
                st.page_link(path, label=label, icon=icon)
            st.divider()
        except StreamlitPageNotFoundError:
            pass  # a page run on its own (as in a unit test) has no menu: app.py is not its entry point
        st.markdown("### Current selection")
        st.markdown(f"**Vehicle:** {text.plain(vehicle.name)}  \n**Cycle:** {text.plain(cycle.name)}")
        slot = st.empty()
        st.caption("The page's URL holds this selection: copy it to share the view.")
        st.caption(f"Words explained: the {glossary.glossary_link('glossary')} on the Learn page.")
        if PRELOAD_SCRIPT:
            st.html(PRELOAD_SCRIPT, unsafe_allow_javascript=True)
    if not live_selection:
        selection(slot, params)
    return slot


def selection(slot, params) -> None:
    """The sidebar's parameter lines (and the locked parameters) in ``slot``, from :func:`page`."""
    pmax = "none" if math.isinf(params.max_regen_w) else f"{params.max_regen_w / 1000:.0f} kW"
    locked = sorted(state.locks())
    box = slot.container()
    box.markdown(
        f"ME **{100 * params.marginal_efficiency:.2f} %** · offset **{params.offset_w:.0f} W**  \n"
        f"accessory **{params.accessory_w:.0f} W** · RF **{100 * params.regen_fraction:.1f} %**  \n"
        f"cutoff {params.cutoff_mph:.1f} mph · regen limit {text.plain(pmax)}"
    )
    if locked:
        box.caption("Locked: " + ", ".join(text.plain(LOCK_LABELS.get(name, name)) for name in locked))


def file_stem(name: str, slug: str | None = None) -> str:
    """A download's file name (no extension) naming vehicle and cycle.

    Pass ``slug`` (``state.slug()`` read during the page run) from code that runs
    outside the session, such as a download button's deferred callable.
    """
    return text.file_name(f"willans_{state.slug() if slug is None else slug}_{name}")


def _non_finite_count(df) -> int:
    numeric = df.select_dtypes(include=[np.number])
    return int((~np.isfinite(numeric.to_numpy(dtype=float))).sum()) if numeric.size else 0


def chart(fig, df, name: str, *, key: str | None = None, missing_ok: tuple[str, ...] = (), on_select=None):
    """A Plotly chart (PNG from its toolbar) with SVG and CSV downloads of the same chart.

    Non-finite values never pass silently: the chart says how many there are,
    and the CSV leaves those cells empty. Columns in ``missing_ok`` may hold
    NaN for "no data" (a cycle without a measurement).
    """
    stem = file_stem(name)
    bad = _non_finite_count(df.drop(columns=[c for c in missing_ok if c in df.columns]))
    if bad:
        st.warning(f"{bad:d} value(s) of this chart are not finite numbers (NaN or infinity); they are left out.")
    extra = {"on_select": on_select, "selection_mode": "points"} if on_select else {}
    event = st.plotly_chart(
        fig, width="stretch", config=export.toolbar_config(stem), key=key or f"chart_{name}", theme=None, **extra
    )
    row = st.container(horizontal=True, gap="small")
    csv_button(row, df, stem, key=f"csv_{key or name}", label="CSV data")
    svg_chart_button(row, key or f"chart_{name}")
    return event


def svg_chart_button(where, chart_key: str) -> None:
    """An SVG download of the chart drawn under ``chart_key``, saved by the browser (``SVG_SCRIPT``).

    The chart is on the page already, so Plotly draws the SVG from it (about a tenth of a second); the file
    name and size are the chart's toolbar settings (``export.toolbar_config``).
    """
    where.html(
        f'<button type="button" class="willans-svg" data-chart="{text.html(chart_key)}">SVG image</button>',
        width="content",
    )


def svg_button(where, figure, stem: str, *, key: str, version: str | None = None) -> None:
    """An SVG download of a figure not on the page, rendered on the server (kaleido and Chromium, a few
    seconds): a button that builds it under a spinner, then saves it (``slow_download``); a chart on the page
    uses ``svg_chart_button``.

    ``figure``: a figure, or a callable that builds one (then only a click builds it, and ``version`` must name
    what it builds: an image built for another version is never offered).
    """
    if not renderer.chromium_available():
        where.button("SVG image", disabled=True, key=key, help="Server-side export needs Chromium")
        return
    if callable(figure):
        if version is None:
            raise TypeError("svg_button needs a version for a figure built on click")
        build = figure
    else:
        build, version = (lambda: figure), version or hashlib.sha1(figure.to_json().encode("utf-8")).hexdigest()
    with contextlib.nullcontext() if where is st else where:
        slow_download(
            "SVG image",
            lambda: export.figure_image(build(), "svg"),
            file_name=f"{stem}.svg",
            mime="image/svg+xml",
            key=key,
            version=version,
            what="the SVG image",
        )


@st.fragment
def slow_download(
    label: str,
    build,
    *,
    file_name: str,
    mime: str,
    key: str,
    version: str,
    what: str,
    icon: str = ":material/image:",
) -> None:
    """A download that takes seconds to build (an SVG rendered by Chromium, the HTML report): a button that builds
    it under a spinner, then the download of what it built. A fragment: its clicks rerun it alone, not the page.

    ``version`` names what ``build`` makes (a hash of the figure, the view): a built file of another version is
    never offered, and is dropped. The bytes stay in the session until the version changes; nothing is built on
    a run that did not ask.
    """
    stored = state.widget(f"{key}_built")
    if stored is not None and stored[0] != version:
        state.set_widget(f"{key}_built", None)  # built for another view: never offered, not kept
        stored = None
    if stored is None:
        if not st.button(label, key=f"{key}_build", icon=icon, help=f"Builds {what} on the server"):
            return
        with st.spinner(f"Building {what} on the server (a few seconds)…"):
            stored = (version, build())
        state.set_widget(f"{key}_built", stored)
    st.download_button(
        f"Save {label}",
        data=lambda built=stored[1]: built,  # the bytes built above for this version: nothing is built again
        file_name=file_name,
        mime=mime,
        key=key,
        on_click="ignore",
        icon=":material/download:",
        type="primary",
    )


def table(
    df,
    name: str,
    *,
    key: str | None = None,
    decimals: int = 3,
    no_data: tuple[str, ...] = (),
    on_select=None,
    short: dict[str, str] | None = None,
    widths: dict[str, int] | None = None,
    static: bool = False,
):
    """A data table (floats shown to ``decimals`` places) with a CSV download of the full values.

    Missing values in the ``no_data`` columns are shown as "no data". With ``on_select`` (e.g.
    ``"rerun"``) one row can be selected; the selection event is returned. ``short`` maps a column
    to a shorter header for a wide table; the full name becomes the header's tooltip and stays the
    CSV's header. ``widths`` fixes columns' widths [px] (a text column wider than its width shows its
    start; the cell's tooltip and the CSV hold all of it).

    ``static``: a plain table of text (``static_table``) for a few rows above a page's first chart, which
    needs none of the interactive grid's code (1.2 MB that a new visitor's browser loads and runs first).
    """
    shown = df.round(decimals)
    for column in no_data:
        if column in shown.columns:
            shown[column] = shown[column].astype(object).where(shown[column].notna(), "no data")
    if static:
        if on_select or short or widths:
            raise TypeError("a static table has no selection, short headers or widths")
        static_table(shown, decimals)
        csv_button(st, df, file_stem(name), key=f"tablecsv_{key or name}", label="CSV")
        return None
    height = 35 * (len(df) + 1) + 3 if len(df) <= 25 else 600
    extra = {"on_select": on_select, "selection_mode": "single-row", "key": f"table_{key or name}"} if on_select else {}
    short, widths = short or {}, widths or {}
    if short or widths:
        extra["column_config"] = {
            column: st.column_config.Column(
                short.get(column), help=column if column in short else None, width=widths.get(column)
            )
            for column in {**short, **widths}
        }
    event = st.dataframe(shown, hide_index=True, width="stretch", height=height, **extra)
    csv_button(st, df, file_stem(name), key=f"tablecsv_{key or name}", label="CSV")
    return event if on_select else None


def _shown(value, decimals: int):
    """A cell as the static table shows it: a float to ``decimals`` places, NaN and None empty."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return f"{value:.{decimals}f}" if isinstance(value, float) else value


def static_table(df, decimals: int = 3) -> None:
    """``df`` as a Markdown table: every header and cell shown literally (``text.plain``), floats to ``decimals``
    places and number columns aligned right, no index."""
    st.markdown(
        "| "
        + " | ".join(text.plain(column) for column in df.columns)
        + " |\n|"
        + "".join(" ---: |" if pd.api.types.is_numeric_dtype(df[column]) else " --- |" for column in df.columns)
        + "\n"
        + "\n".join(
            "| " + " | ".join(text.plain(_shown(value, decimals)) for value in row) + " |"
            for row in df.itertuples(index=False)
        )
    )


def csv_button(where, df, stem: str, *, key: str, label: str) -> None:
    """A download button for a data frame as CSV (non-finite cells left empty).

    ``df``: a data frame, or a callable that builds one (then only a click builds it).
    """
    where.download_button(
        label,
        data=lambda: export.csv_bytes(df() if callable(df) else df),  # built when clicked, not on every rerun
        file_name=f"{stem}.csv",
        mime="text/csv",
        key=key,
        on_click="ignore",
        icon=":material/table:",
    )


def params_json_button(where, vehicle, params, *, key: str, label: str = "Download parameters (JSON)") -> None:
    """A download button for the current parameter set as JSON (loads back on the Tune page)."""
    where.download_button(
        label,
        data=lambda: export.params_json(params, vehicle.vehicle_id),  # built when clicked
        file_name=f"{file_stem('params')}.json",
        mime="application/json",
        key=key,
        on_click="ignore",
        icon=":material/data_object:",
    )
