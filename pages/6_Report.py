"""Report: the current vehicle's figures, tables and parameters as one HTML file, a ZIP of images, JSON."""

import streamlit as st

from ui import components, export, report, state, text

vehicle, cycle, params = components.page("Report")

st.title("Report & export")
st.markdown(
    f"Everything for **{text.plain(vehicle.name)}** on **{text.plain(cycle.name)}** with the current parameters. "
    "Each chart on the other pages also downloads on its own: PNG from its toolbar (camera icon), SVG and CSV from "
    "the buttons beneath it."
)


def _html() -> bytes:
    return report.html(vehicle, cycle, params).encode("utf-8")


SLUG = state.slug()  # read now: the deferred download callables run outside the session


def _zip() -> bytes:
    figs = report.all_figures(vehicle, cycle, params)
    return export.figures_zip({components.file_stem(name, SLUG): fig for name, (fig, _df) in figs.items()})


c1, c2, c3 = st.columns(3)
c1.download_button(
    "HTML report (interactive figures)",
    data=_html,
    file_name=f"{components.file_stem('report')}.html",
    mime="text/html",
    key="w_report_html",
    on_click="ignore",
    icon=":material/description:",
    type="primary",
)
if export.chromium_available():
    c2.download_button(
        "All figures as PNG and SVG (ZIP)",
        data=_zip,
        file_name=f"{components.file_stem('figures')}.zip",
        mime="application/zip",
        key="w_report_zip",
        on_click="ignore",
        icon=":material/folder_zip:",
    )
else:
    c2.button("All figures (ZIP)", disabled=True, help="Server-side image export needs Chromium on this machine")
components.params_json_button(c3, vehicle, params, key="w_report_json", label="Parameters (JSON)")
st.caption("The ZIP is rendered on the server with kaleido and Chromium; it takes up to half a minute after the click.")

for name, df in report.tables(vehicle, cycle, params).items():
    st.subheader(text.plain(report.heading(name)))
    components.table(df, name, key=f"report_{name}")
