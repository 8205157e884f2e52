"""Tune: four parameters against the EPA net Willans line, with auto-fit and the family of exact fits.

The four sliders, the charts they move and the energy table are one in-browser panel
(ui/tune_component): a slider step is evaluated and drawn in the browser, and the server learns the
value at most four times a second. What stays on the server is light: Auto-fit, reset, the regen
cutoff and limit, downloads built when clicked, parameter files and saved tunings.
"""

import math

import streamlit as st

from ui import (
    components,
    export,
    fit_messages,
    glossary,
    labels,
    services,
    state,
    text,
    tune_component,
    tunings_panel,
    uncertainty_view,
)
from willans_core import HARD_LIMITS, TUNED_PARAMETERS, ParameterError, vehicle_ids
from willans_core.epa import cycles_with_epa_data
from willans_core.units import MPS_PER_MPH


def _autofit() -> None:
    """The button's callback only asks: the page body runs the fit, showing that it runs (``_run_autofit``)."""
    if len(state.locks()) == len(TUNED_PARAMETERS):
        state.set_message(
            "info", "All four parameters are locked; unlock one for Auto-fit to fit.", while_all_locked=True
        )
        return
    state.request_autofit()


def _run_autofit() -> None:
    """The Auto-fit that ``_autofit`` asked for, run before the page is built, so that sidebar, URL and panel show
    the fitted values (the fit takes milliseconds; the page's redraw is what takes seconds: see ``FITTING``)."""
    use_us06 = state.widget("w_fit_us06", False)
    cycles = ("udds", "hwfet", "us06") if use_us06 else ("udds", "hwfet")
    result = services.fit(state.current_vehicle(), state.current_params(), state.locked_values(), cycles)
    state.set_params(result.params)
    state.set_message(*fit_messages.autofit_message(result))  # from the fit's records, in the page's words


def _reset() -> None:
    state.set_params(state.current_vehicle().preset)
    thesis = state.vehicle_id() in vehicle_ids()
    state.set_message(
        "info",
        "Parameters reset to the thesis values (Table 4.6)." if thesis else "Parameters reset to the preset.",
    )


def _restored_limit_kw() -> float:
    """The finite regen limit that "no regen power limit" replaced: the last one used, else the preset's, else the motor's."""
    last = state.widget(state.LAST_REGEN_LIMIT)
    if last is not None:
        return last / 1000.0
    preset = state.current_vehicle().preset.max_regen_w
    if math.isfinite(preset):
        return preset / 1000.0
    motor = state.current_vehicle().motor_kw
    return motor if math.isfinite(motor) and motor > 0 else 100.0


def _set_cutoff() -> None:
    """The cutoff box changed: the cutoff alone (the regen limit keeps its value, whatever the limit box shows)."""
    try:
        state.update_param("cutoff_mps", state.widget("w_cutoff") * MPS_PER_MPH)
    except ParameterError as exc:
        state.set_message("error", str(exc))


def _set_limit() -> None:
    """The limit box or the "no regen power limit" box changed: the regen limit alone."""
    try:
        if state.widget("w_nolimit"):
            limit = math.inf
        elif math.isinf(state.current_params().max_regen_w):  # the limit comes back: the one it replaced
            limit = _restored_limit_kw() * 1000.0
        else:
            limit = state.widget("w_pmax") * 1000.0
        state.update_param("max_regen_w", limit)
    except ParameterError as exc:
        state.set_message("error", str(exc))


tune_component.apply_pending()  # a value the browser sent is the state everything below shows
FITTING = state.take_autofit_request()  # only after a click, so the session's state exists
if FITTING:
    _run_autofit()
vehicle, cycle, params, selection_slot = components.page("Tune", live_selection=True)

# Less space above the title, so that Tune's four controls and the net line fit a 1366×768 screen.
st.html('<style>[data-testid="stMainBlockContainer"]{padding-top:2.5rem}</style>')
st.title("Tune")
st.caption(
    f"{text.plain(vehicle.name)}: match the model's {glossary.link('net Willans line')} to EPA's City and Highway "
    "points. Four unknowns and two data points: many parameter sets fit exactly (see the "
    f"{glossary.link('exact fit / family', 'family of exact fits')}; Auto-fit stays in the "
    f"{glossary.link('plausible range', 'plausible ranges')})."
)


if math.isfinite(params.max_regen_w):
    state.set_widget(state.LAST_REGEN_LIMIT, params.max_regen_w)

thesis = vehicle.vehicle_id in vehicle_ids()
with st.container(horizontal=True, gap="small", vertical_alignment="center"):
    st.button("Auto-fit", type="primary", on_click=_autofit, key="w_autofit", icon=":material/auto_fix_high:")
    st.button(
        "Reset to thesis values" if thesis else "Reset to the preset",
        on_click=_reset,
        key="w_reset",
        icon=":material/restart_alt:",
        help=None if thesis else "This vehicle has no thesis values; its preset is the middle of the plausible ranges",
    )
    if "us06" in cycles_with_epa_data(vehicle):
        st.checkbox("fit to City, Highway and US06 (least squares)", key="w_fit_us06")
    limit_text = (
        "no regen power limit" if math.isinf(params.max_regen_w) else f"limit {params.max_regen_w / 1000:.1f} kW"
    )
    with st.popover(f"Regen cutoff {params.cutoff_mph:.1f} mph · {limit_text}", icon=":material/tune:"):
        state.set_widget("w_cutoff", params.cutoff_mph)
        state.set_widget("w_nolimit", math.isinf(params.max_regen_w))
        state.set_widget(
            "w_pmax", _restored_limit_kw() if math.isinf(params.max_regen_w) else params.max_regen_w / 1000
        )
        st.number_input(
            "regen low-speed cutoff [mph]",
            help=labels.help_text("cutoff_mph"),
            min_value=0.0,
            max_value=HARD_LIMITS["cutoff_mps"][1] / MPS_PER_MPH,
            step=0.5,
            format="%.1f",
            key="w_cutoff",
            on_change=_set_cutoff,
        )
        st.checkbox("no regen power limit", key="w_nolimit", on_change=_set_limit)
        # No upper bound: a link may set any finite limit (the registry's range), and a box that clamped it
        # would change the limit the next time any value in this popover changed.
        st.number_input(
            "maximum regen power [kW]",
            help=labels.help_text("max_regen_kw"),
            min_value=HARD_LIMITS["max_regen_w"][0] / 1000.0,
            step=1.0,
            format="%.1f",
            key="w_pmax",
            on_change=_set_limit,
            disabled=math.isinf(params.max_regen_w),
        )


def _show_message(where) -> None:
    message = state.message()
    if message:
        getattr(where, message[0])(text.plain(message[1]))


# ---- downloads: built when clicked, from the parameters of the run that drew the button ----------------------------


#: Tune's downloads: chart name (``ui.page_figures.tune``, and the energy table) -> label.
DOWNLOADS = {
    "net_line": "Net line",
    "bidirectional": "Bi-directional line",
    "efficiency": "Efficiency",
    "energy_table": "Energy table",
    "family": "Exact fits",
}


def _built(v, c, p, name: str, part: int):
    """Part 0 (figure) or 1 (data) of one of Tune's charts, built when its download is clicked."""
    from ui import page_figures  # the plotting stack only for a download (the panel draws in the browser)

    if name == "energy_table":
        return page_figures.energy_table(v, c, p)
    return page_figures.tune(v, c, p)[name][part]


def _downloads(v, c, p) -> None:
    slug = state.slug()
    # The buttons exist only while asked for: a slider step's rerun then builds none of them.
    if not st.toggle(
        "Downloads: chart data (CSV) and images (SVG); PNG from each chart's camera icon", key="w_downloads"
    ):
        return
    for name, label in DOWNLOADS.items():
        stem = components.file_stem(name, slug)
        row = st.container(horizontal=True, gap="small", vertical_alignment="center")
        row.markdown(f"**{text.plain(label)}**", width=160)
        components.csv_button(
            row, lambda name=name: _built(v, c, p, name, 1), stem, key=f"csv_{name}", label="CSV data"
        )
        if name != "energy_table":
            components.svg_button(
                row,
                lambda name=name: _built(v, c, p, name, 0),
                stem,
                key=f"svg_{name}",
                version=f"{name}:{state.view_fingerprint()}",
            )


def _params_json(v) -> None:
    """Download or load a parameter file."""
    p = state.current_params()
    components.params_json_button(st, v, p, key="w_params_json")
    upload = st.file_uploader("load a parameter JSON file", type=["json"], key="w_params_upload")
    if upload is None:
        return
    try:
        loaded, notes = export.params_from_json(upload.getvalue(), p)
    except ParameterError as exc:
        st.error(f"Not loaded: {text.plain(exc)}")
        return
    for note in notes:
        st.caption(text.plain(note))
    if loaded != p and st.button("Apply parameters from the file", key="w_apply_json"):
        state.set_params(loaded)
        st.rerun()  # the whole page: panel, sidebar and URL show the loaded values


@st.fragment
def _tuned(v, c, slot, below, run: dict) -> None:
    """Everything the four tuned values show: the message above the panel, the panel, its downloads and
    parameter file, and (in ``below``) the uncertainty block.

    A value the panel sends reruns only this fragment (not the menu, the header, the regen popover, the
    saved tunings): the value is applied, and the URL and the sidebar's parameter lines (``slot``) are
    brought up to date with it. ``run["fitting"]``: this full run took an Auto-fit request (a fragment rerun,
    which reuses this call's arguments, finds it taken).
    """
    tune_component.apply_pending()  # on the fragment's own rerun; on a full run the page top applied it already
    p = state.current_params()
    state.sync_url()
    components.selection(slot, p)
    fitting = run.pop("fitting", False)  # only on the full run that took the Auto-fit request
    message_slot = st.empty()  # always one element here, so the panel below keeps its place (and its iframe)
    if fitting:  # where the user clicked, until the page has drawn the fitted values (then the result replaces it)
        free = [labels.label(n, with_unit=False) for n in TUNED_PARAMETERS if n not in state.locks()]
        message_slot.status(f"Auto-fit running: fitting {', '.join(free)} and drawing the result…", expanded=False)
    else:
        _show_message(message_slot)
    tune_component.panel(v, c, p, state.locks(), key=state.TUNE_WIDGET)
    _downloads(v, c, p)
    with st.expander("Parameters as JSON: download or load"):
        _params_json(v)
    with below:
        # Uncertainty from EPA's test-to-test spread: a self-contained, cached block below the charts.
        uncertainty_view.tune_section(v, p)
    if fitting:
        _show_message(message_slot)  # the page is drawn: the result replaces the running state


tuned_box = st.container()
# Saved tunings read the store (SQLite) and change only by their own buttons: outside the fragment. Save stores
# the parameters current when it is pressed.
with st.expander("Saved tunings (shared on this server)"):
    tunings_panel.show(vehicle)
uncertainty_box = st.container()
with tuned_box:
    _tuned(vehicle, cycle, selection_slot, uncertainty_box, {"fitting": FITTING})
uncertainty_view.warm(vehicle, params)  # after the page is drawn: the uncertainty block's work, ahead of its toggle
