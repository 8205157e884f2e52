"""Plots: battery power over the cycle, where the energy goes, efficiency and sensitivity."""

import streamlit as st

from ui import components, figures, model, text
from willans_core import TUNED_PARAMETERS

vehicle, cycle, params = components.page("Plots")

st.title("Plots")
st.caption(f"{text.plain(vehicle.name)} on {text.plain(cycle.name)}, with the current parameters.")

result = model.run(vehicle, cycle, params)
traces = model.plot_traces(result)

view = "whole cycle"
if cycle.cycle_id in ("udds", "ftp75"):
    view = st.radio("view", ["whole cycle", "first 505 s (UDDS bag 1)"], horizontal=True, key="w_plots_view")
x_range = (0, 505) if view.startswith("first") else None
fig, df = figures.power_trace(
    traces, f"Speed and battery power: {text.chart(vehicle.name)} on {text.chart(cycle.name)}", x_range
)
components.chart(fig, df, "power_trace")

fig, df = figures.cumulative(traces, f"Cumulative energy: {text.chart(vehicle.name)} on {text.chart(cycle.name)}")
components.chart(fig, df, "cumulative")

fig, df = figures.sankey(*model.sankey_args(result, text.chart(cycle.name)))
components.chart(fig, df, "sankey")

curves = model.efficiency(vehicle, params)
fig, df = figures.efficiency(
    curves, params.marginal_efficiency, "Powertrain efficiency over the power range of City and Highway"
)
components.chart(fig, df, "efficiency")

st.subheader("Sensitivity (each input swept, the others held)")
st.caption(
    "Solid: the full 1 Hz model; dotted: the transfer function Eq. (4.3) with α held at its current value. "
    "The dotted vertical line marks the current value."
)


@st.fragment
def _sensitivity(v, p) -> None:
    """One input's sweep at a time (picking another reruns only this): the page draws one chart, not four."""
    name = st.segmented_control(
        "input swept",
        TUNED_PARAMETERS,
        format_func=lambda n: model.DISPLAY[n][0],
        default=TUNED_PARAMETERS[0],
        required=True,
        key="w_plots_sweep",
    )
    label, unit, factor = model.DISPLAY[name]
    fig, df = figures.sensitivity(model.sweep_one(v, p, name), getattr(p, name), label, factor, unit)
    components.chart(fig, df, f"sensitivity_{name}")


_sensitivity(vehicle, params)

st.subheader("Transfer function (Eq. 4.3) and derivatives (Eq. 4.5–4.8)")
components.table(model.transfer_table(vehicle, params), "transfer_function", key="transfer")
