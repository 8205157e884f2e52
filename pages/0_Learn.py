"""Learn: a student's path through the method, from one Willans line to the net line of a real car.

Layout only: every number comes from willans_core (through ui.services) and every definition from ui.labels.
"""

from dataclasses import replace

import streamlit as st

from ui import components, glossary, labels, page_figures, services, state, text
from willans_core import HARD_LIMITS, epa_net_line
from willans_core.efficiency import willans_efficiency
from willans_core.roadload import ROTATING_INERTIA_FACTOR

vehicle, cycle, params = components.page("Learn")


def try_this(text: str, key: str, *, autofit: bool = False, **changes) -> None:
    """A button that sets parameters of the current vehicle (or runs Auto-fit) and opens the Tune page."""
    if st.button(f"Try this: {text}", key=key, icon=":material/tune:"):
        if changes:
            state.set_params(replace(state.current_params(), **changes))
        if autofit:
            state.request_autofit()  # the Tune page runs it first, as its own button does
        st.switch_page("pages/2_Tune.py")


st.title("Learn")
st.markdown(
    "Five short steps from one straight line to what EPA's test results say about a car's powertrain. "
    "Most steps have a chart you can move or a **Try this** button that opens the Tune page with a change to try. "
    f"Words in the app that need explaining are in the {glossary.glossary_link('glossary')} at the end."
)
st.caption(f"The method, and every Eq. and Table number on these pages, is from {glossary.citation()}")

# ---- 1. a Willans line --------------------------------------------------------------------------------------------
st.header("1. A Willans line")
st.markdown(
    "A machine that turns input power into output power loses some of it. A **Willans line** says the input is a "
    "straight line in the output: $P_{in} = \\text{slope}\\cdot P_{out} + \\text{offset}$ (Eq. 4.1).\n\n"
    "- The **slope** is what each extra kilowatt out costs in. Its inverse, $ME = 1/\\text{slope}$, is the "
    "**marginal efficiency**: the share of each extra kilowatt that gets through.\n"
    "- The **offset** is paid whatever the output, even at zero.\n\n"
    "So with an offset above zero the **efficiency** $P_{out}/P_{in}$ starts at zero and climbs toward $ME$ as the "
    "output grows, from below, without reaching it; with no offset it equals $ME$ at every output. The thesis's "
    "first example: slope 2.5 and offset 1 kW, so $ME = 1/2.5 = 40\\,\\%$."
)
# The primer's sliders sit under its chart, which they redraw. On a session's first run the chart comes first and
# they come with the rest of the page (ui.components.rest_of_page), so the chart reads their values from the session.
PRIMER_DEFAULTS = {"learn_slope": 2.5, "learn_offset": 1.0, "learn_pmax": 20.0}
slope, offset_kw, p_max_kw = (float(value) for value in state.widget_values(PRIMER_DEFAULTS))
figs = page_figures.learn(vehicle, cycle, params, slope=slope, offset_kw=offset_kw, p_max_kw=p_max_kw)
components.chart(*figs["learn_willans_line"], "learn_willans_line")
components.rest_of_page()
c1, c2, c3 = st.columns(3)
c1.slider(
    "slope [kW in per kW out]",
    min_value=1.0,
    max_value=4.0,
    step=0.05,
    key="learn_slope",
    help="What one more kilowatt of output costs in input power; 1 would be a perfect machine.",
)
c2.slider(
    "offset [kW]",
    min_value=0.0,
    max_value=5.0,
    step=0.1,
    key="learn_offset",
    help="The input power paid at any output, even at zero (the line's intercept).",
)
c3.slider(
    "largest output shown [kW]",
    min_value=5.0,
    max_value=100.0,
    step=5.0,
    key="learn_pmax",
    help="The right end of the charts; a larger output brings the efficiency closer to ME.",
)
eff_end = float(willans_efficiency(p_max_kw, slope, offset_kw))
if offset_kw > 0:
    st.caption(
        f"At {p_max_kw:g} kW out the efficiency is {100 * eff_end:.1f} %, below the marginal efficiency "
        f"1/{slope:g} = {100 / slope:.1f} % (the {offset_kw:g} kW offset is still paid). Set the offset to 0 and "
        "the two meet."
    )
else:
    st.caption(
        f"With no offset the efficiency equals the marginal efficiency 1/{slope:g} = {100 / slope:.1f} % at every "
        "output: the two curves lie on each other."
    )

# ---- 2. the net Willans line ----------------------------------------------------------------------------------------
st.header("2. The net Willans line of a real car")
line = epa_net_line(vehicle)
city, highway = line.points
st.markdown(
    f"EPA tests **{text.plain(vehicle.name)}** on two drive cycles, **City** and **Highway**, and publishes the energy it took "
    "from the wall. The method turns each result into one point: the cycle-average power at the wheels "
    "$P_{TR}$ (from the road-load coefficients and the speed trace) against the cycle-average power from the "
    "battery $P_{bat}$ (from EPA's energy and the charging efficiency). Two points make a line: the **net Willans "
    "line**.\n\n"
    f"- Its **slope** is rise over run, $\\Delta P_{{bat}}/\\Delta P_{{TR}}$ = {line.slope:.3f}: the battery "
    "power each extra kilowatt at the wheels costs, averaged over driving, braking and standing.\n"
    f"- Its **net marginal efficiency** is the inverse, $ME_{{net}} = 1/\\text{{slope}}$ = "
    f"{100 * line.marginal_efficiency_net:.1f} %.\n"
    f"- Its **net offset** is where it meets zero wheel power: {line.offset_net_kw:.2f} kW."
)
components.chart(*figs["learn_net_line"], "learn_net_line")
st.caption(
    f"City: {city.tractive_kw:.2f} kW at the wheels, {city.battery_kw:.2f} kW from the battery. "
    f"Highway: {highway.tractive_kw:.2f} kW and {highway.battery_kw:.2f} kW. "
    "Pick another car on the Vehicle & cycle page and come back: the line moves."
)
try_this(
    "Auto-fit the model's line to this one, then move ME on Tune and watch only the model line move",
    key="learn_try_fit",
    autofit=True,
)

# ---- 3. why ME_net can exceed 100 % --------------------------------------------------------------------------------
st.header("3. Why ME_net can exceed 100 %")
st.markdown(
    "ME_net is not the efficiency of any part of the car. It compares two cycles that differ in more than power: "
    "City has more braking, so more energy comes back through regen, and more standing still. "
    "If the car recovers little braking energy, the City point sits higher, the line through the two points gets "
    "flatter, and 1/slope grows, past 100 % if the line is flat enough. Nothing breaks a law of physics: the "
    "line mixes propel, regen and idle seconds. The table shows the model net line of this car at several regen "
    "fractions, the other parameters held."
)
components.table(
    services.net_line_by_regen_fraction(vehicle, params, [0.0, 0.25, 0.5, 0.75, 0.94, 1.0]),
    "learn_me_net_by_rf",
    key="learn_me_net_by_rf",
    decimals=2,
)
try_this("set the regen fraction to 20 % and see model ME_net climb", key="learn_try_rf", regen_fraction=0.2)

# ---- 4. the other symbols --------------------------------------------------------------------------------------------
st.header("4. The other symbols, in words")
transfer = services.transfer_table(vehicle, params)
alpha = dict(zip(transfer["cycle"], transfer["α"], strict=True))  # cycle names (City, Highway) -> α
beta = dict(zip(transfer["cycle"], transfer["β"], strict=True))
rows = [
    ("RF", "regen_fraction", f"{100 * params.regen_fraction:.0f} % (this tuning)"),
    ("α", "alpha", ", ".join(f"{c} {a:.3f}" for c, a in alpha.items())),
    ("β", "beta", ", ".join(f"{c} {b:.3f}" for c, b in beta.items())),
    ("f_i", "inertia_factor", f"{ROTATING_INERTIA_FACTOR:g} (every vehicle)"),
    ("η_chrg", "charge_efficiency", f"{100 * vehicle.charge_efficiency:.1f} % ({vehicle.name})"),
]
for symbol, name, value in rows:
    words = labels.label(name, with_unit=False).removesuffix(f" {symbol}")
    st.markdown(
        f"**{text.plain(symbol)}**, the {text.plain(words)}: {text.plain(labels.help_text(name))} *Here: {text.plain(value)}.*"
    )
st.caption(
    "With them the cycle-average battery power is one formula (Eq. 4.3): "
    "P_bat = P̄_TR+/ME + α·RF·P̄_TR−·ME + β·offset + P_accy, where P̄_TR+ and P̄_TR− are the cycle-average "
    "propelling and braking powers at the wheels. The Plots page sweeps each parameter through it."
)

# ---- 5. try this ---------------------------------------------------------------------------------------------------
st.header("5. Try this on the Tune page")
st.markdown(
    "Each button changes one or two parameters of the current car and opens the Tune page; watch the model's "
    "points on the net line chart and the City and Highway residuals above it."
)
t1, t2 = st.columns(2)
with t1:
    try_this("an ideal powertrain (ME 100 %, offset 0 W)", key="learn_try_ideal", marginal_efficiency=1.0, offset_w=0.0)
    try_this("no regen at all (RF 0 %)", key="learn_try_norf", regen_fraction=0.0)
with t2:
    try_this(
        "double the accessory load: on the net line chart both model points move up by the same kW",
        key="learn_try_acc",
        accessory_w=min(2 * params.accessory_w, HARD_LIMITS["accessory_w"][1]),
    )
    try_this(
        "a large offset (1500 W): on the net line chart the City point, with more standing, moves up less",
        key="learn_try_offset",
        offset_w=1500.0,
    )

# ---- glossary and the thesis -----------------------------------------------------------------------------------------
st.header("Glossary", anchor=glossary.GLOSSARY_ANCHOR)
st.caption("The words the pages use, each in a sentence or two. Links on the other pages lead here.")
terms = list(glossary.TERMS.items())
g1, g2 = st.columns(2)
for i, (term, (anchor, words)) in enumerate(terms):
    where = g1 if i < (len(terms) + 1) // 2 else g2
    where.subheader(text.plain(term), anchor=anchor)
    where.markdown(text.plain(words))
st.header("The thesis", anchor="thesis")
st.markdown(
    f"{glossary.citation()} The app implements its bi-directional Willans line method; docs/METHOD.md restates it "
    "with the same equation and table numbers."
)
