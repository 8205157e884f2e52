"""Tune: four parameters against the EPA net Willans line, with auto-fit and the family of exact fits."""

import math

import pandas as pd
import streamlit as st

from ui import components, export, figures, labels, model, state, tunings
from willans_core import HARD_LIMITS, TUNED_PARAMETERS, ParameterError, load_cycle, vehicle_ids
from willans_core.epa import cycles_with_epa_data
from willans_core.params import PARAMS
from willans_core.units import MPS_PER_MPH

vehicle, cycle, params = components.page("Tune")

st.title("Tune")
st.caption(
    f"{vehicle.name}: match the model's net Willans line to EPA's City and Highway points. "
    "Four unknowns and two data points: many parameter sets fit exactly (see the heat map)."
)

STEPS = {name: PARAMS[name].step for name in TUNED_PARAMETERS}
FINE_STEPS = {name: PARAMS[name].fine_step for name in TUNED_PARAMETERS}
FORMATS = {name: PARAMS[name].fmt for name in TUNED_PARAMETERS}


def on_grid(value: float, low: float, high: float, step: float) -> float:
    """The nearest slider position ``low + k·step`` inside [low, high], free of float noise."""
    k = round((min(max(value, low), high) - low) / step)
    return round(low + k * step, 9)


def _set_from(name: str, key: str, factor: float) -> None:
    try:
        state.update_param(name, st.session_state[key] / factor)
    except ParameterError as exc:
        st.session_state[state.FIT_MESSAGE] = ("error", str(exc))


def _toggle_lock(name: str) -> None:
    if st.session_state[f"w_lock_{name}"]:
        state.locks().add(name)
    else:
        state.locks().discard(name)


def _autofit() -> None:
    if len(state.locks()) == len(TUNED_PARAMETERS):
        st.session_state[state.FIT_MESSAGE] = (
            "info",
            "All four parameters are locked; unlock one for Auto-fit to fit.",
        )
        return
    use_us06 = st.session_state.get("w_fit_us06", False)
    cycles = ("udds", "hwfet", "us06") if use_us06 else ("udds", "hwfet")
    result = model.fit(state.current_vehicle(), state.current_params(), state.locked_values(), cycles)
    state.set_params(result.params)
    residuals = ", ".join(f"{c} {components.signed_pct(r, 3)}" for c, r in result.residual_pct.items())
    kind = "success" if result.exact and result.plausible else "warning"
    text = f"Auto-fit: {result.message}. Residuals: {residuals}."
    bounds = "; ".join(map(str, result.binding_bounds))
    if bounds and bounds not in result.message:
        text += f" Bounds: {bounds}."
    # The core names parameters and cycles as the CLI does, with fractions: the page's words and percent.
    st.session_state[state.FIT_MESSAGE] = (kind, labels.readable_message(text))


def _reset() -> None:
    state.set_params(state.current_vehicle().preset)
    thesis = state.vehicle_id() in vehicle_ids()
    st.session_state[state.FIT_MESSAGE] = (
        "info",
        "Parameters reset to the thesis values (Table 4.6)." if thesis else "Parameters reset to the preset.",
    )


def _set_advanced() -> None:
    try:
        cutoff = st.session_state["w_cutoff"] * MPS_PER_MPH
        limit = math.inf if st.session_state["w_nolimit"] else st.session_state["w_pmax"] * 1000.0
        state.update_param("cutoff_mps", cutoff)
        state.update_param("max_regen_w", limit)
    except ParameterError as exc:
        st.session_state[state.FIT_MESSAGE] = ("error", str(exc))


controls, charts = st.columns([1, 2.2], gap="large")
with controls:
    st.button(
        "Auto-fit", type="primary", on_click=_autofit, key="w_autofit", width="stretch", icon=":material/auto_fix_high:"
    )
    thesis = vehicle.vehicle_id in vehicle_ids()
    st.button(
        "Reset to thesis values" if thesis else "Reset to the preset",
        on_click=_reset,
        key="w_reset",
        width="stretch",
        icon=":material/restart_alt:",
        help=None if thesis else "This vehicle has no thesis values; its preset is the middle of the plausible ranges",
    )
    if "us06" in cycles_with_epa_data(vehicle):
        st.checkbox("fit to City, Highway and US06 (least squares)", key="w_fit_us06")
    message = st.session_state.get(state.FIT_MESSAGE)
    if message:
        getattr(st, message[0])(message[1])

    for name in TUNED_PARAMETERS:
        label, unit, factor = model.DISPLAY[name]
        low, high = (limit * factor for limit in HARD_LIMITS[name])
        value = getattr(params, name) * factor
        skey, nkey, lkey = f"w_{name}_slider", f"w_{name}_num", f"w_lock_{name}"
        # The slider holds the value on its own step grid, exactly as the browser would snap it: an off-grid
        # value (94.89999999999999, or an auto-fit's 476.84 W) would be snapped and sent back as a change,
        # which can overwrite a move made meanwhile. The number input keeps the exact value.
        st.session_state[skey] = on_grid(value, low, high, STEPS[name])
        st.session_state[nkey] = round(value, 9)
        st.session_state[lkey] = name in state.locks()
        head, lock = st.columns([3, 2])
        head.markdown(f"**{label}** [{unit}]", help=labels.help_text(name))
        lock.toggle("lock", key=lkey, on_change=_toggle_lock, args=(name,), help="Auto-fit keeps a locked value")
        s_col, n_col = st.columns([3, 2])
        s_col.slider(
            f"{label} [{unit}]",
            min_value=low,
            max_value=high,
            step=STEPS[name],
            key=skey,
            on_change=_set_from,
            args=(name, skey, factor),
            label_visibility="collapsed",
        )
        n_col.number_input(
            f"{label} exact [{unit}]",
            min_value=low,
            max_value=high,
            step=FINE_STEPS[name],
            format=FORMATS[name],
            key=nkey,
            on_change=_set_from,
            args=(name, nkey, factor),
            label_visibility="collapsed",
        )

    with st.expander("Advanced: regen cutoff and power limit"):
        st.session_state["w_cutoff"] = params.cutoff_mph
        st.session_state["w_nolimit"] = math.isinf(params.max_regen_w)
        st.session_state["w_pmax"] = 100.0 if math.isinf(params.max_regen_w) else params.max_regen_w / 1000.0
        st.number_input(
            "regen low-speed cutoff [mph]",
            help=labels.help_text("cutoff_mph"),
            min_value=0.0,
            max_value=HARD_LIMITS["cutoff_mps"][1] / MPS_PER_MPH,
            step=0.5,
            key="w_cutoff",
            on_change=_set_advanced,
        )
        st.checkbox("no regen power limit", key="w_nolimit", on_change=_set_advanced)
        st.number_input(
            "maximum regen power [kW]",
            help=labels.help_text("max_regen_kw"),
            min_value=1.0,
            max_value=2000.0,
            step=5.0,
            key="w_pmax",
            on_change=_set_advanced,
            disabled=math.isinf(params.max_regen_w),
        )

    with st.expander("Parameters as JSON: download or load"):
        components.params_json_button(st, vehicle, params, key="w_params_json")
        upload = st.file_uploader("load a parameter JSON file", type=["json"], key="w_params_upload")
        if upload is not None:
            try:
                loaded, notes = export.params_from_json(upload.getvalue(), params)
            except ParameterError as exc:
                st.error(f"Not loaded: {exc}")
            else:
                for note in notes:
                    st.caption(note)
                if loaded != params:
                    st.button(
                        "Apply parameters from the file",
                        on_click=state.set_params,
                        args=(loaded,),
                        key="w_apply_json",
                    )

    with st.expander("Saved tunings"):
        store = tunings.TuningStore()
        if store.notice:
            st.warning(store.notice)
        st.caption(f"Stored in {store.path}")
        name = st.text_input("name for the current parameters", key="w_tuning_name", max_chars=tunings.MAX_NAME_LENGTH)
        if st.button("Save", key="w_tuning_save"):
            try:
                store.save(vehicle.vehicle_id, name, params)
                st.success(f"Saved {name.strip()!r}.")
            except ParameterError as exc:
                st.error(str(exc))
        saved = store.list(vehicle.vehicle_id)
        for t in saved:
            c1, c2, c3 = st.columns([3, 1, 1])
            p = t.params
            c1.markdown(
                f"**{components.md_escape(t.name)}**: ME {100 * p.marginal_efficiency:.2f} %, offset {p.offset_w:.0f} W, "
                f"accessory {p.accessory_w:.0f} W, RF {100 * p.regen_fraction:.1f} %"
            )
            c2.button("Load", key=f"w_tload_{t.id}", on_click=state.set_params, args=(p,))
            c3.button("Delete", key=f"w_tdel_{t.id}", on_click=store.delete, args=(t.id,))
        if len(saved) >= 2:
            rows = []
            for t in saved:
                res = model.residuals_pct(vehicle, t.params)
                lines = model.net_lines(vehicle, t.params)[1]
                rows.append(
                    {
                        "name": t.name,
                        "ME [%]": 100 * t.params.marginal_efficiency,
                        "offset [W]": t.params.offset_w,
                        "accessory [W]": t.params.accessory_w,
                        "RF [%]": 100 * t.params.regen_fraction,
                        "City residual [%]": res["udds"],
                        "Highway residual [%]": res["hwfet"],
                        "model ME_net [%]": 100 * lines.marginal_efficiency_net,
                    }
                )
            st.markdown("Compare saved tunings")
            components.table(pd.DataFrame(rows), "saved_tunings", key="saved_tunings")

with charts:
    epa_line, model_line = model.net_lines(vehicle, params)
    residuals = model.residuals_pct(vehicle, params)
    m1, m2, m3, m4 = st.columns(4)
    m1.metric(
        "City residual", components.signed_pct(residuals["udds"]), help="model minus EPA net battery energy, % of EPA"
    )
    m2.metric(
        "Highway residual",
        components.signed_pct(residuals["hwfet"]),
        help="model minus EPA net battery energy, % of EPA",
    )
    m3.metric(
        "EPA ME_net",
        f"{100 * epa_line.marginal_efficiency_net:.2f} %",
        f"offset {epa_line.offset_net_kw:.3f} kW",
        delta_color="off",
        delta_arrow="off",
    )
    m4.metric(
        "model ME_net",
        f"{100 * model_line.marginal_efficiency_net:.2f} %",
        f"offset {model_line.offset_net_kw:.3f} kW",
        delta_color="off",
        delta_arrow="off",
    )
    fig, df = figures.net_line(epa_line, model_line, f"Net Willans line: {vehicle.name}")
    components.chart(fig, df, "net_line")

    result = model.run(vehicle, cycle, params)
    traces, lines, points = model.bidirectional_inputs(result, vehicle, params)
    fig, df = figures.bidirectional(
        traces, lines, points, f"Bi-directional Willans line: {vehicle.name} on {cycle.name}"
    )
    components.chart(fig, df, "bidirectional")

    st.subheader("Energy by phase (Table 4.4 layout)")
    results = {cid: model.run(vehicle, load_cycle(cid), params) for cid in ("udds", "hwfet")}
    if cycle.cycle_id not in results:
        results[cycle.cycle_id] = result
    components.table(model.energy_table(results), "energy_table", key="energy_table", decimals=2)

    st.subheader("Family of exact fits")
    family = model.family(vehicle, params)
    ranges = family.ranges()
    color_by = st.radio(
        "colour by",
        ["accessory_w", "offset_w"],
        format_func={"accessory_w": "accessory load", "offset_w": "offset"}.get,
        horizontal=True,
        key="w_family_color",
    )
    fig, df = figures.family_heatmap(family, params.as_dict(), color_by)
    components.chart(fig, df, "family")
    if ranges.count:
        r = ranges.ranges
        st.caption(
            f"{ranges.count} of {ranges.total} grid points fit both EPA points exactly with all four parameters in their "
            f"plausible ranges: ME {100 * r['marginal_efficiency'][0]:.1f}–{100 * r['marginal_efficiency'][1]:.1f} %, "
            f"offset {r['offset_w'][0]:.0f}–{r['offset_w'][1]:.0f} W, accessory {r['accessory_w'][0]:.0f}–{r['accessory_w'][1]:.0f} W, "
            f"RF {100 * r['regen_fraction'][0]:.0f}–{100 * r['regen_fraction'][1]:.0f} %."
        )
    else:
        st.caption(
            "No grid point fits both EPA points exactly inside the plausible ranges; Auto-fit names the bound that binds."
        )
