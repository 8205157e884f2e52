"""Label & range: the window sticker from the model, design what-ifs in miles, and cold weather."""

import math

import streamlit as st

from ui import components, glossary, label_view, labels, page_figures, page_inputs, services, state, text
from willans_core import ParameterError
from willans_core.cold import COLD_RATIO_BAND, cold_fit
from willans_core.label import vehicle_label
from willans_core.label_check import error_summary, label_check
from willans_core.whatif import (
    TORNADO_FRACTION,
    WhatIf,
    accessory_curve,
    whatif_label,
)

vehicle, cycle, params = components.page("Label & range")
st.title("Label & range")
st.caption(
    f"What EPA prints on the window sticker, from the model's City ({glossary.link('UDDS / City', 'UDDS')}) and "
    f"Highway ({glossary.link('HWFET / Highway', 'HWFET')}) energy with the current "
    "parameters: label = 0.7 × unadjusted (the 30 % cap of the derived 5-cycle method, which binds for every EV "
    f"above 65.6 MPGe City: {glossary.link('0.7 cap', 'the 0.7 cap')}; {glossary.link('MPGe')}), combined 55 % City / 45 % Highway on energy per mile, kWh/100 mi at the wall plug "
    "(DC energy over the charging efficiency), range = usable energy over the adjusted combined DC energy per mile. "
    "The label always uses City and Highway, whatever the current cycle."
)

# ---- usable energy ------------------------------------------------------------------------------------------------

known = vehicle.usable_kwh if math.isfinite(vehicle.usable_kwh) else None
usable_in = page_inputs.number(
    st, "usable battery energy [kWh] (0 = unknown: no range in miles)", "usable_kwh", step=0.5, format="%.1f"
)
usable = usable_in if usable_in else None
if known is not None:
    st.caption(f"{known:g} kWh is the thesis's Table 4.1 value for this vehicle.")
else:
    implied = label_view.implied_usable(vehicle)
    if implied is not None:
        st.caption(
            f"The EPA gives no usable energy for this vehicle. Its fueleconomy.gov label implies about "
            f"{implied:.1f} kWh (label range × kWh/100 mi × charging efficiency): an estimate you may enter, "
            "not a measurement."
        )
    else:
        st.caption("The EPA gives no usable energy for this vehicle; enter one to see the range in miles.")

base = vehicle_label(vehicle, params, usable_kwh=usable)
residuals = services.residuals_pct(vehicle, params)
if max(abs(r) for r in residuals.values()) > 1.0:
    measured = label_view.measured_label(vehicle, usable)
    st.warning(
        f"The current parameters miss EPA's City and Highway energy by {labels.signed_pct(residuals['udds'])} and "
        f"{labels.signed_pct(residuals['hwfet'])}, so this label is the model's, not EPA's: Auto-fit on the Tune "
        f"page first. EPA's own unadjusted values give {measured.city.label_mpge:.0f} / "
        f"{measured.highway.label_mpge:.0f} / {measured.combined.label_mpge:.0f} MPGe."
    )
m = st.columns(5)
m[0].metric("City label", f"{base.city.label_mpge:.0f} MPGe")
m[1].metric("Highway label", f"{base.highway.label_mpge:.0f} MPGe")
m[2].metric("Combined label", f"{base.combined.label_mpge:.0f} MPGe")
m[3].metric("Combined [kWh/100 mi]", f"{base.combined.label_kwh_per_100mi:.1f}")
m[4].metric("Range", "unknown" if base.range_mi is None else f"{base.range_mi:.0f} mi")
st.caption(f"Method used: **{text.plain(base.method)}**; charging efficiency {base.charge_efficiency:.3f}.")
components.table(label_view.label_table(base), "label_values", decimals=2, no_data=("range [mi]",), static=True)
printed = label_view.printed_label(vehicle)
if printed is not None:
    st.caption(
        f"fueleconomy.gov prints for {printed['year']:d} {text.plain(printed['make'])} {text.plain(printed['model'])} "
        f"(id {text.plain(printed['fueleconomy_gov_id'])}): {printed['city_label_mpge']:.0f} / {printed['highway_label_mpge']:.0f} / "
        f"{printed['comb_label_mpge']:.0f} MPGe, {printed['comb_kwh_per_100mi']:.0f} kWh/100 mi, "
        f"{printed['range_mi']:.0f} mi, from {printed['ucity_unadj_mpge']:.1f} / {printed['uhighway_unadj_mpge']:.1f} "
        f"unadjusted (label factor {printed['city_label_mpge'] / printed['ucity_unadj_mpge']:.3f} City)."
    )

# ---- tornado: which input moves the range most (before the what-ifs that change them) -----------------------

in_miles = usable is not None
st.subheader(f"Tornado: ±{100 * TORNADO_FRACTION:.0f} % of each input → Δ range")
st.caption(
    "Each input at 0.9× and 1.1× its current value, the others held; Δ of the combined label range"
    + (" in miles." if in_miles else " in percent (no usable energy given).")
    + " Mass here moves inertia only (A has its own bar); ME and RF cannot pass 100 % (clipped)."
)
figs = page_figures.label(vehicle, cycle, params, usable_kwh=usable)
components.chart(*figs["tornado"], "tornado")
components.rest_of_page()

# ---- what-ifs -----------------------------------------------------------------------------------------------------

st.subheader("Design what-ifs")
st.caption(
    "Changes on top of the current vehicle and parameters; every Δ is what-if minus baseline. "
    "Mass moves the test mass (and A with it, unless unticked); Cd·A moves C by ½·ρ·Δ(Cd·A)."
)
c1, c2, c3 = st.columns(3)
# Any number may be typed; one out of range stays in its box with the reason below it, and no what-if is computed.
with c1:
    mass_delta = page_inputs.number(st, "mass change [kg]", "wi_mass", step=10.0)
    state.set_widget("w_wi_rolling", state.widget("wl_wi_rolling", True))  # kept across pages, as the boxes
    rolling = st.checkbox(
        "A scales with the mass (rolling resistance)",
        key="w_wi_rolling",
        on_change=lambda: state.set_widget("wl_wi_rolling", state.widget("w_wi_rolling")),
    )
    scale_a = page_inputs.number(st, "road load A [% of now]", "wi_a", step=1.0)
    scale_b = page_inputs.number(st, "road load B [% of now]", "wi_b", step=1.0)
    scale_c = page_inputs.number(st, "road load C [% of now]", "wi_c", step=1.0)
    cda_delta = page_inputs.number(st, "Cd·A change [m²]", "wi_cda", step=0.01, format="%.3f")
with c2:
    me_delta = page_inputs.number(st, "marginal efficiency change [percentage points]", "wi_me", step=0.5)
    offset_delta = page_inputs.number(st, "offset change [W]", "wi_off", step=10.0)
    acc_delta = page_inputs.number(st, "accessory load change [W]", "wi_acc", step=10.0)
    rf_delta = page_inputs.number(st, "regen fraction change [percentage points]", "wi_rf", step=1.0)
with c3:
    cutoff_delta = page_inputs.number(st, "regen cutoff change [mph]", "wi_cut", step=0.5)
    limit_kw = page_inputs.number(st, "regen power limit [kW] (0 = keep)", "wi_limit", step=10.0)
    extra = page_inputs.number(st, "heating or cooling load [W] (what-if, not a measurement)", "wi_extra", step=50.0)
inputs = (mass_delta, scale_a, scale_b, scale_c, cda_delta, me_delta, offset_delta, acc_delta, rf_delta)
refused = [x is None for x in (*inputs, cutoff_delta, limit_kw, extra)]

result = None
if any(refused):
    st.warning("No what-if computed: correct the value marked above (the allowed range is beside it).")
else:
    try:
        values = dict(
            zip(
                ("wi_mass", "wi_a", "wi_b", "wi_c", "wi_cda", "wi_me", "wi_off", "wi_acc", "wi_rf"),
                inputs,
                strict=True,
            ),
            wi_cut=cutoff_delta,
            wi_limit=limit_kw,
            wi_extra=extra,
        )
        whatif = page_inputs.whatif_from_values(params, values, rolling_with_mass=rolling)
        result = whatif_label(vehicle, params, whatif, usable_kwh=usable)
    except ParameterError as exc:
        st.error(f"This what-if cannot be computed: {text.plain(exc)}")

if result is not None:
    d = result.deltas()["combined"]
    new = result.changed.combined
    changed = whatif != WhatIf()
    w = st.columns(4)
    w[0].metric(
        "what-if combined label", f"{new.label_mpge:.1f} MPGe", f"{d['label_mpge']:+.2f} MPGe" if changed else None
    )
    w[1].metric(
        "what-if combined [kWh/100 mi]",
        f"{new.label_kwh_per_100mi:.2f}",
        f"{d['label_kwh_per_100mi']:+.3f}" if changed else None,
        delta_color="inverse",
    )
    if d["range_mi"] is None:
        w[2].metric("what-if range", "unknown", labels.signed_pct(d["range_pct"]) if changed else None)
    else:
        w[2].metric("what-if range", f"{new.range_mi:.1f} mi", f"{d['range_mi']:+.1f} mi" if changed else None)
    w[3].metric("range change", labels.signed_pct(d["range_pct"]))
    if not changed:
        st.caption("No change yet: set one of the inputs above.")
    if extra > 0:
        st.info(f"The {extra:.0f} W heating or cooling load is a what-if on the model, not a measurement.")
    table = label_view.whatif_table(result)
    components.table(table, "whatif", decimals=3, no_data=("baseline", "what-if", "Δ"), static=True)
    whatif_figs = page_figures.label(vehicle, cycle, params, usable_kwh=usable, whatif=result)
    components.chart(*whatif_figs["whatif_label"], "whatif_label")


st.subheader("Range per 100 W of accessory load")
curve = accessory_curve(vehicle, params, usable_kwh=usable)
per = curve.per_100w_mi if in_miles else curve.per_100w_pct
unit = "mi" if in_miles else "%"
st.caption(
    f"+100 W of always-on load costs {per['city']:+.2f} {text.plain(unit)} City, {per['highway']:+.2f} {text.plain(unit)} Highway and "
    f"{per['combined']:+.2f} {text.plain(unit)} combined: the slower the cycle, the longer each mile draws it."
)
components.chart(*figs["accessory_range"], "accessory_range")

# ---- cold weather -------------------------------------------------------------------------------------------------

st.subheader("Cold weather: the EPA's 20 °F FTP tests")
low, high = COLD_RATIO_BAND
st.caption(
    "The Test Car List's Charge Depleting 20 °F FTP results, each row's unit confirmed against the same "
    f"configuration's warm City test (cold energy {low:g}–{high:g}× warm under exactly one reading). The heating "
    "load is the constant extra load the model needs on FTP-75 to match the cold result, keeping the warm tuning "
    "(the auto-fit to City and Highway): the load the model needs, not a measured heater power."
)
if label_view.has_cold_result(vehicle):
    fit = cold_fit(vehicle, usable_kwh=usable)
    k = st.columns(4)
    k[0].metric("cold, 20 °F FTP [kWh/100 mi]", f"{fit.cold_kwh_per_100mi:.1f}")
    k[1].metric(
        "warm model, FTP-75 [kWh/100 mi]",
        f"{fit.warm_ftp_kwh_per_100mi:.1f}",
        f"{fit.increase_pct:+.1f} % cold",
        delta_color="off",
    )
    k[2].metric("fitted heating load", f"{fit.heating_w:.0f} W")
    k[3].metric(
        "cold range (FTP-75, unadjusted)", "unknown" if fit.cold_range_mi is None else f"{fit.cold_range_mi:.0f} mi"
    )
    st.caption(
        f"Printed {fit.test.printed_value:g} ({text.plain(fit.test.printed_unit)}): {text.plain(fit.test.reason)}."
    )
    if fit.test.catalogue_id != vehicle.vehicle_id:
        st.caption(
            "This thesis vehicle keeps its own charging efficiency and usable energy here; the chart below uses "
            "every vehicle's catalogue row (charging efficiency 0.88), so its bar differs a little."
        )
else:
    st.info(
        f"{text.plain(vehicle.name)} has no confirmed 20 °F result. Try a heating load on it in the what-ifs above "
        "(a what-if, not a measurement), or select a row of the table below to open that vehicle."
    )
with components.running("Fitting the heating load of every vehicle with a 20 °F result…") as done:
    fits = label_view.cold_fits_table()
    done(f"Heating load fitted for {len(fits)} vehicles with a 20 °F result")
fleet_figs = page_figures.label_fleet(vehicle, cycle, params)
components.chart(
    *fleet_figs["heating"],
    "heating",
    missing_ok=("usable kWh (label-implied)", "warm FTP range [mi]", "cold FTP range [mi]"),
)
st.caption(
    "Cold and warm ranges on FTP-75 (dynamometer, unadjusted) use the usable energy each vehicle's fueleconomy.gov "
    "label implies (label range × kWh/100 mi × charging efficiency): an estimate, within 3 % of Table 4.1 for the "
    "thesis vehicles."
)
event = components.table(
    fits,
    "cold_fits",
    decimals=1,
    no_data=("usable kWh (label-implied)", "warm FTP range [mi]", "cold FTP range [mi]"),
    on_select="rerun",
)
st.caption("Select a row (the box at its left) to open that vehicle on this page.")
picked = (event or {}).get("selection", {}).get("rows", [])
if picked:
    state.pop_value("table_cold_fits")  # acted on once: the selection does not pull the page back later
    if fits.iloc[picked[0]]["id"] != state.vehicle_id():
        state.set_vehicle(str(fits.iloc[picked[0]]["id"]))
    st.rerun()
st.markdown("**Unit check of every 20 °F FTP test** (used and excluded, with the reason)")
components.table(label_view.cold_tests_table(), "cold_tests", decimals=2, no_data=("cold kWh/100 mi",))

# ---- how good is the label arithmetic ------------------------------------------------------------------------------

st.subheader("The model's label against fueleconomy.gov")
with components.running("Checking the label of every matching catalogue vehicle…") as done:
    check = label_view.label_check_table()
    done(f"Label checked for {len(check)} catalogue vehicles against fueleconomy.gov")
summary_cap = error_summary([r for r in label_check() if r.fueleconomy_method == "0.7 cap"])
summary_all = error_summary()
st.caption(
    f"{len(check):d} catalogue vehicles match a fueleconomy.gov row (same year, make, base model and unadjusted values "
    f"within 1 %), each with its auto-fitted parameters. Where the printed label is 0.7 × unadjusted "
    f"({summary_cap['count']:d}), the combined error has median {summary_cap['median_pct']:+.2f} % and p90 "
    f"{summary_cap['p90_abs_pct']:.2f} % (EPA prints whole MPGe). Over all, median {summary_all['median_pct']:+.2f} %, "
    f"p90 {summary_all['p90_abs_pct']:.1f} %, worst {summary_all['worst']['error_pct']:+.1f} % "
    f"({text.plain(summary_all['worst']['name'])}): makers that ran the full 5-cycle tests (many Teslas) print more than 0.7×."
)
components.chart(*fleet_figs["label_check"], "label_check")
