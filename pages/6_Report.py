"""Report: the current vehicle's figures, tables and parameters as one HTML file, a ZIP of images, JSON."""

import streamlit as st

from ui import components, export, logs_view, page_inputs, renderer, report, state, text
from willans_core import ParameterError

vehicle, cycle, params = components.page("Report")
export.warm_renderer()  # Chromium for the ZIP starts while the page is read, not when Prepare is clicked

st.title("Report & export")
st.markdown(
    f"Everything for **{text.plain(vehicle.name)}** on **{text.plain(cycle.name)}** with the current parameters. "
    "Each chart on the other pages also downloads on its own: PNG from its toolbar (camera icon), SVG and CSV from "
    "the buttons beneath it."
)


LOGS = logs_view.report_content()  # the Real-world logs page's trips and fit, when any are loaded


def _html() -> bytes:
    return report.html(vehicle, cycle, params, LOGS).encode("utf-8")


SLUG = state.slug()  # read now: the deferred download callables run outside the session
VIEW = (
    state.view_fingerprint() + logs_view.fingerprint()
)  # a prepared ZIP is offered only for the view it was made from


def _whatif():
    values = page_inputs.whatif_values()
    if values is None:
        return None
    try:
        return page_inputs.whatif_from_values(params, values, rolling_with_mass=state.widget("wl_wi_rolling", True))
    except ParameterError:  # Label & range says why and draws no what-if
        return None


def _compared():
    """The vehicles chosen on Compare (None when never chosen: the thesis vehicles, in page_figures already)."""
    ids = page_inputs.chosen_compare()
    if not ids:
        return None
    out = [v for v in (state.compared_vehicle(vid, vehicle) for vid in ids) if v is not None]
    return out or None


#: What the ZIP holds: label -> image formats. SVG is vector (reports, print) and renders in about half the time of
#: both; PNG is what every document tool opens. The default is both, as each chart's own toolbar offers PNG too.
ZIP_FORMATS = {"PNG and SVG": ("png", "svg"), "SVG only": ("svg",), "PNG only": ("png",)}


def _prepare_zip(status, formats: tuple[str, ...], label: str) -> tuple[bytes, int]:
    """Build the figures, then render each in ``formats``, with the progress in ``status``."""
    status.write("Building the figures from the model…")
    figs = report.zip_figures(
        vehicle,
        cycle,
        params,
        usable_kwh=page_inputs.usable_kwh(),
        whatif=_whatif(),
        compare_vehicles=_compared(),
        charge_efficiency=state.charge_efficiency(),
    )
    if LOGS:
        figs.update(LOGS["figures"])
    named = {components.file_stem(name, SLUG): fig for name, (fig, _df) in figs.items()}
    bar = status.progress(0.0, text=f"Rendering {len(named)} figures ({label})…")

    def show(done: int, total: int) -> None:
        bar.progress(done / total, text=f"{done} of {total} images rendered ({len(named)} figures, {label})")

    data = export.figures_zip(named, formats=formats, progress=show)
    return data, len(formats) * len(named)


c1, c2, c3 = st.columns(3)
with c1:  # built on click under a spinner (a few seconds), then offered; kept for this view only
    components.slow_download(
        "HTML report (interactive figures)",
        _html,
        file_name=f"{components.file_stem('report')}.html",
        mime="text/html",
        key="w_report_html",
        version=VIEW,
        what="the HTML report",
        icon=":material/description:",
    )
zip_label = next(iter(ZIP_FORMATS))
if renderer.chromium_available():
    zip_label = c2.radio(
        "images in the ZIP",
        list(ZIP_FORMATS),
        key="w_report_zip_formats",
        help="SVG is vector (it scales for print) and renders in about half the time of both; PNG is 2400 × 1400 px (8 inches at 300 dpi).",
    )
zip_cell = c2.empty()  # the Prepare button, then (same place) the download of what it prepared
components.params_json_button(c3, vehicle, params, key="w_report_json", label="Parameters (JSON)")
zip_status = st.empty()  # the ZIP's running state and its result, one element whatever happens
if renderer.chromium_available():
    zip_view = f"{VIEW}|{'+'.join(ZIP_FORMATS[zip_label])}"  # a ZIP of other formats is another ZIP
    prepared = state.prepared_zip(zip_view)
    if prepared is None and zip_cell.button(
        f"Prepare a ZIP of all figures ({zip_label})",
        key="w_report_zip_prepare",
        icon=":material/folder_zip:",
        help="Renders every figure on the server with kaleido and Chromium.",
    ):
        with zip_status.status("Preparing the ZIP of all figures…", state="running", expanded=True) as running:
            data, images = _prepare_zip(running, ZIP_FORMATS[zip_label], zip_label)
            running.update(label=f"ZIP ready: {images} images", state="complete", expanded=False)
        state.set_prepared_zip(zip_view, data, images)
        prepared = data, images
    if prepared is not None:
        data, images = prepared
        zip_cell.download_button(
            f"Download the ZIP of all figures ({zip_label})",
            data=lambda data=data: data,  # the bytes prepared above for this view: nothing is rendered again
            file_name=f"{components.file_stem('figures')}.zip",
            mime="application/zip",
            key="w_report_zip",
            on_click="ignore",
            icon=":material/download:",
        )
        zip_status.status(
            f"ZIP ready: {images} images ({len(data) / 1e6:.1f} MB) for {text.plain(vehicle.name)} on "
            f"{text.plain(cycle.name)} with the current parameters",
            state="complete",
            expanded=False,
        )
    else:
        zip_status.caption(
            "The ZIP is rendered on the server when asked for; a change of vehicle, cycle, parameters or "
            "image formats asks for a new one."
        )
else:
    zip_cell.button("All figures (ZIP)", disabled=True, help="Server-side image export needs Chromium on this machine")

for name, df in report.tables(vehicle, cycle, params).items():
    st.subheader(text.plain(report.heading(name)))
    components.table(df, name, key=f"report_{name}")
if LOGS:
    st.subheader(text.plain(report.heading("logs")))
    for line in LOGS["lines"]:
        st.caption(text.plain(line))
    for name, df in LOGS["tables"].items():
        st.markdown(f"**{text.plain(report.heading(name))}**")
        components.table(df, name, key=f"report_{name}")
