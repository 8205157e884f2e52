"""Compare: the eight thesis vehicles side by side."""

import streamlit as st

from ui import components, figures, model

components.page("Compare")
st.title("Compare")
st.caption("The eight thesis vehicles: EPA net Willans lines, their ME_net and offset, and the tuned parameters.")

per_tonne = st.toggle("normalise by test mass (per tonne)", key="w_compare_norm")
df = model.fleet_fits()
fig, data = figures.compare_lines(model.compare_lines(df, per_tonne), per_tonne)
components.chart(fig, data, "compare_netlines")
columns = [
    "vehicle",
    "test_mass_kg",
    "ME_net [%]",
    "offset_net [kW]",
    "thesis ME [%]",
    "thesis offset [W]",
    "thesis accessory [W]",
    "thesis RF [%]",
    "fit ME [%]",
    "fit offset [W]",
    "fit accessory [W]",
    "fit RF [%]",
    "fit plausible",
]
components.table(df[columns], "compare_table", key="compare_table")
st.caption("Thesis: Table 4.6. Fit: this tool's auto-fit (RF 94 % unless the data need less; see the Tune page).")
