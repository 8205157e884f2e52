"""Willans EV Lab: the home page (what the tool does, the method, a quick start, a primer for students).

The other pages are the files in pages/; ui.components.page() draws the navigation and the sidebar."""

import numpy as np
import streamlit as st

from ui import components, figures
from willans_core.efficiency import willans_efficiency, willans_input_w

components.page("Home")


st.title("Willans EV Lab")
st.markdown(
    "Turn **public EPA test data** into an understanding of an electric vehicle's powertrain with the "
    "**bi-directional Willans line**: a 1 Hz backward model from EPA road-load coefficients (A, B, C) and test "
    "mass over the EPA drive cycles, a powertrain with one marginal efficiency for both directions, a constant "
    "offset, an always-on accessory load and regen braking, matched to EPA's City and Highway energy use."
)

st.subheader("The method in five lines")
st.markdown(
    "1. **Tractive power** each second: $P_{TR} = (A + Bv + Cv^2 + m f_i a)\\,v$, with $f_i = 1.04$ (Eq. 3.2–3.7).\n"
    "2. **Propel**: $P_{bat} = P_{TR}/ME + \\text{offset} + P_{accy}$ (Eq. 3.12–3.13).\n"
    "3. **Brake**: $P_{bat} = RF\\,P_{TR}\\,ME + \\text{offset} + P_{accy}$ above 5 mph, "
    "capped at the regen power limit (Eq. 3.14–3.16); **idle** draws $P_{accy}$ (Eq. 3.17).\n"
    "4. **EPA points**: $E_{DC} = 33{,}700/\\text{MPGe} \\cdot \\eta_{chrg}$ gives a cycle-average battery "
    "power for City and Highway (Eq. 3.21–3.24).\n"
    "5. **Net Willans line** through the two points: its slope gives $ME_{net}$, its intercept the net offset. "
    "Tuning makes the model's line match EPA's."
)
st.subheader("Power flow")
st.graphviz_chart(
    """
    digraph {
      rankdir=LR; node [shape=box, style="rounded,filled", fillcolor="#f5f5f5", fontname="Arial"];
      battery [label="Battery", fillcolor="#dbe9f6"]; pt [label="Powertrain\\n(Willans line:\\nslope 1/ME, offset)"];
      wheels [label="Wheels\\nP_TR"]; road [label="Road load\\nA + Bv + Cv²"]; acc [label="Accessories\\nP_accy"];
      friction [label="Friction brakes"];
      battery -> pt [label="propel"]; pt -> wheels [label="P_TR > 0"]; wheels -> road;
      battery -> acc [label="always on"];
      wheels -> pt [label="regen RF·P_TR\\n(> 5 mph)", color="#2ca02c", fontcolor="#2ca02c"];
      pt -> battery [label="× ME", color="#2ca02c", fontcolor="#2ca02c"];
      wheels -> friction [label="the rest"];
    }
    """
)

st.subheader("Quick start")
st.markdown(
    "1. **Vehicle & cycle**: pick one of the eight thesis vehicles (or enter your own A, B, C and EPA results) and a "
    "drive cycle (or upload one).\n"
    "2. **Tune**: move the sliders, or press **Auto-fit**, until the model's net Willans line meets EPA's; the heat "
    "map shows every other parameter set that fits as well.\n"
    "3. **Plots**: battery power over the cycle, where the energy goes, efficiency and sensitivity curves.\n"
    "4. **Validate** on US06, **Compare** the eight vehicles, and **Report** everything as HTML, CSV, JSON or images."
)

st.subheader("Primer: what a Willans line says about efficiency")
st.markdown(
    "A Willans line relates input to output power by a straight line, $P_{in} = \\text{slope}\\cdot P_{out} + "
    "\\text{offset}$ (Eq. 4.1). Its **marginal efficiency** is $1/\\text{slope}$: the share of each extra kilowatt "
    "that gets through. The offset is paid at any load, so the **efficiency** $P_{out}/P_{in}$ starts at zero and "
    "climbs toward the marginal efficiency as output grows, never reaching it. The thesis's opening example: "
    "slope 2.5 and offset 1 kW give a marginal efficiency of 40 %."
)
c1, c2, c3 = st.columns(3)
slope = c1.slider("slope [kW/kW]", min_value=1.0, max_value=4.0, value=2.5, step=0.05, key="primer_slope")
offset_kw = c2.slider("offset [kW]", min_value=0.0, max_value=5.0, value=1.0, step=0.1, key="primer_offset")
p_max_kw = c3.slider("largest output [kW]", min_value=5.0, max_value=100.0, value=20.0, step=5.0, key="primer_pmax")
p_out = np.linspace(0.0, p_max_kw, 200)
fig, df = figures.primer(
    p_out, willans_input_w(p_out, slope, offset_kw), willans_efficiency(p_out, slope, offset_kw), slope, offset_kw
)
components.chart(fig, df, "primer")
st.caption(
    f"At {p_max_kw:g} kW output the efficiency is {100 * float(willans_efficiency(p_max_kw, slope, offset_kw)):.1f} %, "
    f"below the marginal efficiency of {100 / slope:.1f} %."
)
