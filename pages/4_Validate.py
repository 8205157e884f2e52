"""Validate: predictions beyond City and Highway against measured data, and the three-point fit."""

import streamlit as st

from ui import components, glossary, labels, page_figures, services, text, uncertainty_view
from willans_core import CycleDataError, ParameterError
from willans_core.cycles import cycle_from_csv

vehicle, cycle, params = components.page("Validate")

st.title("Validate")
st.caption(
    f"{text.plain(vehicle.name)}: parameters tuned on City and Highway predict other cycles (docs/METHOD.md §8). "
    f"Measured data exist for the 2019 Tesla Model X on {glossary.link('US06')} City and US06 Highway (thesis "
    f"{glossary.link('Eq. 4.x, Table 4.x', 'Table 4.7')}); each prediction has its {glossary.link('interval (90 %)')}."
)

extra = None
upload = st.file_uploader(
    "add your own cycle (CSV with time in s and speed in mph, km/h or m/s)",
    type=["csv", "txt"],
    key="w_validate_upload",
)
if upload is not None:
    try:
        extra = cycle_from_csv(upload.getvalue(), name=upload.name)
    except CycleDataError as exc:
        st.error(f"This file was not loaded: {text.plain(exc)}")

figs = page_figures.validate(vehicle, cycle, params, extra_cycle=extra)
try:
    fig, df = figs["validation"]
except ParameterError as exc:
    st.error(f"{text.plain(upload.name)} is left out: {text.plain(exc)}")
    figs = page_figures.validate(vehicle, cycle, params)
    fig, df = figs["validation"]
components.chart(fig, df, "validation", missing_ok=("measured_wh_per_mi", "pct_diff"))
components.rest_of_page()
TABLE_NAMES = {
    "predicted_wh_per_mi": "predicted [DC Wh/mi]",
    "measured_wh_per_mi": "measured [DC Wh/mi]",
    "pct_diff": "difference [% of measured]",
}
components.table(
    df.rename(columns=TABLE_NAMES),
    "validation_table",
    key="validation_table",
    no_data=(TABLE_NAMES["measured_wh_per_mi"], TABLE_NAMES["pct_diff"]),
)
measured = df.dropna(subset=["measured_wh_per_mi"])
if len(measured) > 2:
    beyond = measured[~measured.cycle.isin(["udds", "hwfet"])]
    st.markdown(
        "Beyond City and Highway: "
        + ", ".join(
            f"**{text.plain(labels.cycle_label(r.cycle, r.name))}** {r.pct_diff:+.1f} %" for r in beyond.itertuples()
        )
        + " (model minus measured, % of measured)."
    )
else:
    st.info(
        f"{text.plain(vehicle.name)} has no measured data beyond City and Highway; the table shows predictions only."
    )

uncertainty_view.validate_section(vehicle, params)  # predictions with intervals

st.subheader("Three-point net Willans line (City, Highway, whole US06)")
epa_line, model_line, full = services.three_point_lines(vehicle, params)
components.chart(*figs["netline_3pt"], "netline_3pt")
if full:
    c1, c2 = st.columns(2)
    c1.metric(
        "EPA: ME_net, offset_net, R²",
        f"{100 * epa_line.marginal_efficiency_net:.2f} %, {epa_line.offset_net_kw:.3f} kW, {epa_line.r2:.4f}",
    )
    c2.metric(
        "Model: ME_net, offset_net, R²",
        f"{100 * model_line.marginal_efficiency_net:.2f} %, {model_line.offset_net_kw:.3f} kW, {model_line.r2:.4f}",
    )
    st.caption("The whole-US06 EPA point combines the measured US06 City and Highway parts by distance.")
else:
    st.metric(
        "Model: ME_net, offset_net, R²",
        f"{100 * model_line.marginal_efficiency_net:.2f} %, {model_line.offset_net_kw:.3f} kW, {model_line.r2:.4f}",
    )
    st.info(
        f"{text.plain(vehicle.name)} has no measured US06 data, so the EPA line has only its City and Highway points."
    )
