"""Vehicle & cycle: pick a vehicle (or define one) and a drive cycle; see their data."""

import math

import pandas as pd
import streamlit as st

from ui import components, field_checks, glossary, labels, page_figures, services, state, text
from willans_core import CycleDataError, cycle_from_csv, cycle_ids
from willans_core.cycles import BUILT_IN_CYCLES, MAX_SAMPLES
from willans_core.epa import epa_dc_wh_per_mi
from willans_core.search import search, search_rows

components.page("Vehicle & cycle")
st.title("Vehicle & cycle")
st.caption(
    f"Pick a vehicle (the thesis's eight, any battery-electric car of the EPA Test Car List, or your own "
    f"{glossary.link('road load A, B, C', 'road load A, B, C')} and {glossary.link('test mass (ETW)', 'test mass')}) and a "
    f"drive cycle ({glossary.link('UDDS / City', 'UDDS')}, {glossary.link('HWFET / Highway', 'HWFET')}, "
    f"{glossary.link('US06')} or your own). Every page uses this choice."
)

# The eight thesis vehicles first, then every battery-electric vehicle of the EPA Test Car List.
VEHICLE_NAMES = {row["id"]: row["label"] for row in search_rows("", limit=None)}
VEHICLE_NAMES[state.CUSTOM_ID] = "Custom vehicle (your own A, B, C and EPA results)"


#: Where the custom-vehicle form's refused values are kept (field -> why), until the next submit.
CUSTOM_FIELD_ERRORS = "wl_custom_field_errors"
#: The custom vehicle's number boxes: label and the allowed range (low, high, unit, low excluded), the core's
#: (willans_core.vehicles: Vehicle and custom_vehicle check the same ranges).
CUSTOM_LABELS = {
    "a_lbf": "A [lbf]",
    "b_lbf_per_mph": "B [lbf/mph]",
    "c_lbf_per_mph2": "C [lbf/mph²]",
    "test_mass_kg": "test mass (EPA ETW) [kg]",
    "charge_efficiency": "charging efficiency [fraction]",
    "usable_kwh": "usable battery [kWh]",
    "recharge_ac_kwh": "AC recharge [kWh]",
}
#: The boxes' number formats (others Streamlit's own) and the ones with a glossary help text.
CUSTOM_FORMATS = {"a_lbf": "%.3f", "b_lbf_per_mph": "%.5f", "c_lbf_per_mph2": "%.6f", "charge_efficiency": "%.3f"}
CUSTOM_HELP = {"a_lbf", "b_lbf_per_mph", "c_lbf_per_mph2", "test_mass_kg", "charge_efficiency"}
CUSTOM_RANGES = {
    "a_lbf": (-50.0, 500.0, "lbf", False),
    "b_lbf_per_mph": (-5.0, 10.0, "lbf/mph", False),
    "c_lbf_per_mph2": (0.0, 1.0, "lbf/mph²", False),
    "test_mass_kg": (300.0, 10_000.0, "kg", False),
    "city": (10.0, 500.0, "MPGe", False),  # in DC Wh/mi 20 to 2000 (_submit_custom)
    "highway": (10.0, 500.0, "MPGe", False),
    "charge_efficiency": (0.5, 1.0, "", False),
    "usable_kwh": (0.0, 500.0, "kWh", True),
    "recharge_ac_kwh": (0.0, 600.0, "kWh", True),
}


def _submit_custom() -> None:
    """The form's submit: each value checked against its range (the reasons shown below the boxes), then the core."""
    inputs = {field_name: state.widget(f"w_custom_{field_name}") for field_name in state.CUSTOM_DEFAULTS}
    skip = {"usable_kwh", "recharge_ac_kwh"} if inputs["charge_mode"] != "energies" else {"charge_efficiency"}
    errors = {}
    for field_name, (low, high, unit, above) in CUSTOM_RANGES.items():
        if field_name in skip:
            continue
        if field_name in ("city", "highway") and inputs["energy_unit"] != "MPGe":
            low, high, unit = 20.0, 2000.0, "DC Wh/mi"
        why = field_checks.problem(inputs[field_name], low, high, unit, above=above)
        if why is not None:
            errors[field_name] = why
    state.set_widget(CUSTOM_FIELD_ERRORS, errors)
    if not errors:
        state.submit_custom(inputs)  # the core's own checks (usable above AC, ...) say why in custom_error


def _on_vehicle():
    state.set_vehicle(state.widget("w_vehicle"))


def _on_cycle():
    state.set_cycle(state.widget("w_cycle"))


def _custom_vehicle_form() -> None:
    """The custom vehicle's form, its refused values marked, and why the last submit was not used."""
    custom = state.custom_inputs()
    # Stable keys, filled from the stored inputs only when missing: a correction after an invalid submit
    # is never lost (a widget's value= changing between runs would give it a new identity).
    for field_name, value in custom.items():
        state.default_widget(f"w_custom_{field_name}", value)
    errors = state.widget(CUSTOM_FIELD_ERRORS) or {}
    with st.form("custom_vehicle"):
        st.text_input("name", max_chars=80, key="w_custom_name")

        def box(where, field_name: str, label: str | None = None) -> None:
            # Any number is taken; a refused one keeps its entry and says why below the box.
            label = label or CUSTOM_LABELS[field_name]
            helped = field_name in CUSTOM_HELP
            where.number_input(
                label,
                key=f"w_custom_{field_name}",
                format=CUSTOM_FORMATS.get(field_name),
                help=labels.help_text(field_name) if helped else None,
            )
            field_checks.show(where, label, errors.get(field_name))

        def choice(label: str, names: dict[str, str], field_name: str) -> None:
            st.radio(label, list(names), format_func=names.get, horizontal=True, key=f"w_custom_{field_name}")

        c1, c2, c3 = st.columns(3)
        box(c1, "a_lbf")
        box(c2, "b_lbf_per_mph")
        box(c3, "c_lbf_per_mph2")
        box(st, "test_mass_kg")
        choice("EPA energy given as", {"MPGe": "MPGe", "Wh/mi": "DC Wh/mi"}, "energy_unit")
        unit = "MPGe" if state.widget("w_custom_energy_unit") == "MPGe" else "DC Wh/mi"
        c4, c5 = st.columns(2)
        box(c4, "city", f"City (UDDS) [{unit}]")
        box(c5, "highway", f"Highway (HWFET) [{unit}]")
        choice(
            "charging efficiency from",
            {"efficiency": "a value", "energies": "usable and AC recharge energy"},
            "charge_mode",
        )
        c6, c7, c8 = st.columns(3)
        box(c6, "charge_efficiency")
        box(c7, "usable_kwh")
        box(c8, "recharge_ac_kwh")
        st.form_submit_button("Use this vehicle", type="primary", on_click=_submit_custom)
    custom_error = state.custom_error()
    if errors:
        st.error(
            f"Custom vehicle not used: {len(errors)} value(s) out of range, marked above. "
            f"Still using {text.plain(state.current_vehicle().name)}; correct them and press 'Use this vehicle' "
            "again."
        )
    elif custom_error is not None:
        st.error(
            f"Custom vehicle not used: {text.plain(custom_error)}. "
            f"Still using {text.plain(state.current_vehicle().name)}; "
            "correct the value above and press 'Use this vehicle' again."
        )


left, right = st.columns(2)
with left:
    st.subheader("Vehicle")
    state.set_widget("w_vehicle", state.vehicle_id())
    if state.vehicle_id() not in VEHICLE_NAMES:
        VEHICLE_NAMES[state.vehicle_id()] = state.current_vehicle().name
    query = st.text_input(
        "find a vehicle (any model year EPA listed it under; spaces, punctuation and nicknames such as chevy or vw "
        "do not matter)",
        key="w_vehicle_search",
        placeholder="e.g. ioniq5, 2023 model y, chevy bolt",
    )
    options = list(VEHICLE_NAMES)
    if query.strip():
        found = search(query, limit=None)
        for note in found.lead_notes(query):
            st.caption(text.plain(note))
        if found.vehicles:
            options = [v.vehicle_id for v in found.vehicles]
            st.caption(f"{len(options)} vehicle(s) match; pick one below.")
        for note in found.excluded_notes():
            st.caption(text.plain(note))
        if state.vehicle_id() not in options:
            options.insert(0, state.vehicle_id())
    st.selectbox(
        f"vehicle: type part of a make, model or year to search {len(VEHICLE_NAMES) - 1} vehicles",
        options=options,
        format_func=VEHICLE_NAMES.get,
        key="w_vehicle",
        on_change=_on_vehicle,
    )
    if state.is_catalogue(state.vehicle_id()):
        state.set_widget("w_charge_eff", state.charge_efficiency())
        st.number_input(
            "charging efficiency for EPA catalogue vehicles [fraction] (the Test Car List gives none; 0.88 by default)",
            min_value=state.CHARGE_RANGE[0],
            max_value=state.CHARGE_RANGE[1],
            step=0.01,
            format="%.3f",
            key="w_charge_eff",
            help=labels.help_text("charge_efficiency"),
            on_change=lambda: state.set_charge_efficiency(state.widget("w_charge_eff")),
        )
    custom_error = state.custom_error()
    expanded = state.vehicle_id() == state.CUSTOM_ID or custom_error is not None
    with st.expander("Custom vehicle", expanded=expanded):
        if components.hidden_until_rest(expanded):
            st.caption("The form comes with the rest of the page…")  # opened before the first chart has drawn
        else:
            _custom_vehicle_form()


with right:
    st.subheader("Drive cycle")
    options = cycle_ids() + ([state.UPLOAD_ID] if state.uploaded_cycle() else [])
    names = {cid: BUILT_IN_CYCLES[cid].name for cid in cycle_ids()}
    if state.uploaded_cycle():
        names[state.UPLOAD_ID] = f"Uploaded: {state.uploaded_cycle()[0]}"
    state.set_widget("w_cycle", state.cycle_id() if state.cycle_id() in options else "udds")
    st.selectbox("cycle", options=options, format_func=names.get, key="w_cycle", on_change=_on_cycle)
    upload = st.file_uploader(
        f"or upload a CSV: a time column in seconds and a speed column naming its unit (mph, km/h or m/s), at most {MAX_SAMPLES} rows",
        type=["csv", "txt"],
        key="w_upload",
    )
    if upload is not None:
        data = upload.getvalue()
        try:
            new_cycle = cycle_from_csv(data, name=upload.name)
        except CycleDataError as exc:
            st.error(f"This file was not loaded: {text.plain(exc)}")
        else:
            if state.uploaded_cycle() != (upload.name, data):
                state.set_uploaded_cycle(upload.name, data)
                state.set_cycle(state.UPLOAD_ID)
                st.rerun()
            for note in new_cycle.notes:
                st.info(f"{text.plain(upload.name)}: {text.plain(note)}")

vehicle = state.current_vehicle()
cycle = state.current_cycle()
params = state.current_params()

st.divider()
c1, c2 = st.columns(2)
with c1:
    st.subheader(text.plain(vehicle.name))
    a_n, b_n, c_n = vehicle.road_load_si
    rows = [
        ("test mass (EPA ETW)", f"{vehicle.test_mass_kg:.1f} kg"),
        ("road load A", f"{vehicle.a_lbf:g} lbf ({a_n:.2f} N)"),
        ("road load B", f"{vehicle.b_lbf_per_mph:g} lbf/mph ({b_n:.4f} N/(m/s))"),
        ("road load C", f"{vehicle.c_lbf_per_mph2:g} lbf/mph² ({c_n:.5f} N/(m/s)²)"),
        ("drive", vehicle.drive or "–"),
        ("motor power", "–" if math.isnan(vehicle.motor_kw) else f"{vehicle.motor_kw:g} kW"),
        ("usable battery", "–" if math.isnan(vehicle.usable_kwh) else f"{vehicle.usable_kwh:g} kWh"),
        ("AC recharge energy", "–" if math.isnan(vehicle.recharge_ac_kwh) else f"{vehicle.recharge_ac_kwh:g} kWh"),
        (
            "charging efficiency",
            f"{100 * vehicle.charge_efficiency:.1f} %"
            + (" (suspect: outside 85–92 %)" if vehicle.charge_efficiency_suspect else ""),
        ),
        ("City (UDDS)", f"{vehicle.mpge('udds'):.1f} MPGe = {epa_dc_wh_per_mi(vehicle, 'udds'):.1f} DC Wh/mi"),
        ("Highway (HWFET)", f"{vehicle.mpge('hwfet'):.1f} MPGe = {epa_dc_wh_per_mi(vehicle, 'hwfet'):.1f} DC Wh/mi"),
        ("label range", "–" if math.isnan(vehicle.label_range_mi) else f"{vehicle.label_range_mi:g} mi"),
    ]
    for cid in vehicle.measured_cycles:
        if cid not in ("udds", "hwfet"):
            rows.append(
                (f"measured {cid}", f"{vehicle.mpge(cid):.1f} MPGe = {epa_dc_wh_per_mi(vehicle, cid):.1f} DC Wh/mi")
            )
    rows.append(("source", vehicle.source))
    vdf = pd.DataFrame(rows, columns=["quantity", "value"])
    components.table(vdf, "vehicle", key="vehicle", static=True)
    if vehicle.charge_efficiency_suspect:
        st.warning(
            "The charging efficiency is outside 85–92 %, the range the method calls plausible (docs/METHOD.md §4)."
        )

with c2:
    st.subheader(text.plain(cycle.name))
    s = cycle.stats
    sdf = pd.DataFrame(
        [
            ("duration", f"{s.duration_s:.0f} s"),
            ("distance", f"{s.distance_mi:.3f} mi"),
            ("average speed", f"{s.average_speed_mph:.2f} mph"),
            ("maximum speed", f"{s.max_speed_mph:.1f} mph"),
            ("peak acceleration", f"{s.peak_accel_mps2:.2f} m/s²"),
            ("peak deceleration", f"{s.peak_decel_mps2:.2f} m/s²"),
            ("idle time", f"{s.idle_s:.0f} s ({100 * s.idle_s / s.duration_s:.1f} %)"),
            ("stops", f"{s.stops}"),
        ],
        columns=["statistic", "value"],
    )
    components.table(sdf, "cycle_stats", key="cycle_stats", static=True)
    for note in cycle.notes:
        st.caption(f"Note: {text.plain(note)}")
    if cycle.cycle_id in ("us06-city", "us06-highway"):
        st.caption(
            "US06 parts count only their own steps of one run of the whole US06 (docs/METHOD.md §1); the trace shows all of US06."
        )

figs = page_figures.vehicle_and_cycle(vehicle, cycle, params)
components.chart(*figs["speed_trace"], "speed_trace")
components.rest_of_page()

result = services.run(vehicle, cycle, params)
if "tractive_split" not in figs:
    st.info(
        f"{text.plain(cycle.name)} covers no distance, so energy per mile is undefined; the vehicle only draws its accessory load."
    )
else:
    split = result.energies.tractive_wh_per_mi
    components.chart(*figs["tractive_split"], "tractive_split")
    st.caption(
        f"Tractive energy on {text.plain(cycle.name)}: propel {float(split['propel']):.1f}, brake {float(split['brake']):.1f}, "
        f"net {float(split['net']):.1f} Wh/mi (Eq. 3.8–3.9)."
    )
