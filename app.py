"""Willans EV Lab: the home page (what the tool does, the method, a quick start, a primer for students).

The other pages are the files in pages/; ui.components.page() draws the navigation and the sidebar."""

import streamlit as st

from ui import components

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
    "5. **Net Willans line** through the two points: its slope is $\\Delta P_{bat}/\\Delta P_{TR}$ and "
    "$ME_{net} = 1/\\text{slope}$ = $\\Delta P_{TR}/\\Delta P_{bat}$; its intercept is the net offset. "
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
    "1. **Vehicle & cycle**: pick one of the eight thesis vehicles or any EPA catalogue vehicle (or enter your own "
    "A, B, C and EPA results) and a drive cycle (or upload one).\n"
    "2. **Tune**: move the sliders, or press **Auto-fit**, until the model's net Willans line meets EPA's; the heat "
    "map shows every other parameter set that fits as well.\n"
    "3. **Plots**: battery power over the cycle, where the energy goes, efficiency and sensitivity curves.\n"
    "4. **Validate** on US06, **Compare** vehicles side by side, and **Report** everything as HTML, CSV, JSON or "
    "images."
)

st.subheader("New to Willans lines?")
st.markdown(
    "The **Learn** page walks through the method step by step: a Willans line you can move, the net Willans line "
    "of a real car with its two EPA points, why $ME_{net}$ can exceed 100 %, and RF, α, β, $f_i$ and "
    "$\\eta_{chrg}$ in words, with buttons that try each idea on the Tune page."
)
st.page_link("pages/0_Learn.py", label="Start on the Learn page", icon=":material/school:")
