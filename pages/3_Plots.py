"""Plots: battery power over the cycle, where the energy goes, efficiency and sensitivity."""

import streamlit as st

from ui import components, glossary, page_figures, services, text
from willans_core import TUNED_PARAMETERS

vehicle, cycle, params = components.page("Plots")

st.title("Plots")
st.caption(
    f"{text.plain(vehicle.name)} on {text.plain(cycle.name)}, with the current parameters: the 1 Hz model behind the "
    f"{glossary.link('Willans line')} ({glossary.link('Eq. 4.x, Table 4.x', 'equation numbers')} are the thesis's)."
)

view = "whole cycle"
if cycle.cycle_id in page_figures.BAG1_CYCLES:
    view = st.radio("view", ["whole cycle", "first 505 s (UDDS bag 1)"], horizontal=True, key="w_plots_view")
figs = page_figures.plots(vehicle, cycle, params, bag1=view.startswith("first"))
components.chart(*figs["power_trace"], "power_trace")
components.rest_of_page()
for name in ("cumulative", "sankey", "efficiency"):
    components.chart(*figs[name], name)

st.subheader("Sensitivity (each input swept, the others held)")
st.caption(
    "Solid: the full 1 Hz model; dotted: the transfer function Eq. (4.3) with α held at its current value. "
    "The dotted vertical line marks the current value."
)


@st.fragment
def _sensitivity(v, c, p) -> None:
    """One input's sweep at a time (picking another reruns only this): the page draws one chart, not four."""
    name = st.segmented_control(
        "input swept",
        TUNED_PARAMETERS,
        format_func=lambda n: services.DISPLAY[n][0],
        default=TUNED_PARAMETERS[0],
        required=True,
        key="w_plots_sweep",
    )
    components.chart(*page_figures.plots(v, c, p, sweeps=(name,))[f"sensitivity_{name}"], f"sensitivity_{name}")


_sensitivity(vehicle, cycle, params)

st.subheader("Transfer function (Eq. 4.3) and derivatives (Eq. 4.5–4.8)")
components.table(services.transfer_table(vehicle, params), "transfer_function", key="transfer")
