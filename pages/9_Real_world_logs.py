"""Real-world logs: upload logged trips, predict them second by second, fit the powertrain to them, use it on Tune."""

import streamlit as st

from ui import components, glossary, logs_view, state, text
from willans_core.search import search, search_rows

components.page("Real-world logs")
st.title("Real-world logs")
st.caption(
    "Bring logged drives (speed with battery voltage and current, or battery power; optionally elevation, heating "
    "and A/C power, temperatures): each second is a point on the bi-directional "
    f"{glossary.link('Willans line')}. The page predicts "
    "every trip with the chosen parameters, fits ME, offset, accessory load, RF and a cold loss term to the trips "
    "(least squares on per-second battery power; intervals by a bootstrap over whole trips) and hands the fit to "
    'Tune. Logs at any rate are averaged over whole seconds (docs/METHOD.md, "Logged drives").'
)

# ---- trips --------------------------------------------------------------------------------------------------------

UPLOAD_KEY = logs_view.upload_key()


def _on_upload():
    uploaded = state.widget(UPLOAD_KEY) or []
    logs_view.add_notes(logs_view.replace_uploads({f.name: f.getvalue() for f in uploaded}))


up, side = st.columns([3, 2])
with up:
    st.file_uploader(
        "trip logs: CSV, TSV or ';'-separated, UTF-8 or Latin-1, any sample rate, one header row naming each "
        "column and its unit",
        type=logs_view.UPLOAD_TYPES,
        accept_multiple_files=True,
        key=UPLOAD_KEY,
        on_change=_on_upload,
    )
    errors_slot = st.container()  # each bad file's message, next to the uploader
with side:
    if st.button(
        f"Load {len(logs_view.SAMPLE_TRIPS)} sample trips",
        key="w_logs_samples",
        icon=":material/download:",
        disabled=not logs_view.sample_available(),
        help="Logged drives of a BMW i3 (60 Ah) around Munich in 2019 (TUM, DOI 10.21227/6jr9-5235): two summer "
        "and two winter trips at 1 Hz.",
    ):
        logs_view.add_notes(logs_view.load_samples())
    st.caption("Sample trips: a BMW i3 around Munich, 2 summer and 2 winter trips (TUM, 2019).")
    trips = logs_view.files()
    if trips:
        st.caption(f"{len(trips)} trip(s) loaded: " + ", ".join(text.plain(n) for n in trips))
        if st.button("Remove all trips", key="w_logs_clear", icon=":material/delete:"):
            logs_view.clear_files()  # the uploader starts empty too (a new key)
            st.rerun()
for note in logs_view.pop_notes():
    st.warning(text.plain(note))

# ---- settings -----------------------------------------------------------------------------------------------------

settings = logs_view.settings()
VEHICLE_NAMES = {row["id"]: row["label"] for row in search_rows("", limit=None)}
if state.vehicle_id() == state.CUSTOM_ID:
    VEHICLE_NAMES[state.CUSTOM_ID] = f"the custom vehicle of the Vehicle & cycle page ({state.current_vehicle().name})"
if settings["vehicle"] not in VEHICLE_NAMES:
    state.set_log_setting("vehicle", logs_view.DEFAULT_VEHICLE)
    settings = logs_view.settings()

c1, c2, c3 = st.columns([3, 1, 2])
with c1:
    query = st.text_input("find the trips' vehicle", key="w_logs_vehicle_search", placeholder="e.g. 2014 i3, bolt")
    options = list(VEHICLE_NAMES)
    if query.strip():
        found = search(query, limit=None)
        matched = [v.vehicle_id for v in found.vehicles if v.vehicle_id in VEHICLE_NAMES]
        if matched:
            options = matched
            st.caption(f"{len(matched)} vehicle(s) match; pick one below.")
        else:
            st.caption("No vehicle matches; every vehicle is listed below.")
        if settings["vehicle"] not in options:
            options.insert(0, settings["vehicle"])
    state.set_widget("w_logs_vehicle", settings["vehicle"])
    st.selectbox(
        "vehicle of the trips (road load and test mass; the TUM trips are a 2014 BMW i3)",
        options,
        format_func=VEHICLE_NAMES.get,
        key="w_logs_vehicle",
        on_change=lambda: state.set_log_setting("vehicle", state.widget("w_logs_vehicle")),
    )
with c2:
    low, high = logs_view.mass_limits()
    state.set_widget("w_logs_mass", float(settings["extra_mass_kg"]))
    st.number_input(
        "extra mass [kg]",
        min_value=low,
        max_value=high,
        step=5.0,
        key="w_logs_mass",
        help="Driver, passengers and load on top of EPA's test mass (which already holds 300 lb over curb weight).",
        on_change=lambda: state.set_log_setting("extra_mass_kg", float(state.widget("w_logs_mass"))),
    )
with c3:
    state.set_widget("w_logs_sign", settings["sign"])
    st.radio(
        "sign of the logged battery current (or power)",
        logs_view.sign_choices(),
        format_func=logs_view.SIGN_LABELS.get,
        key="w_logs_sign",
        on_change=lambda: state.set_log_setting("sign", state.widget("w_logs_sign")),
    )

if not trips:
    st.info(
        "No trips loaded yet: upload one or more logs above, or load the sample trips. A log needs a speed column "
        "(km/h, mph or m/s) and battery voltage and current, or battery power (W or kW)."
    )
    fig, df = logs_view.model_line_figure(logs_view.vehicle_of(logs_view.vehicle_key(settings["vehicle"])))
    components.chart(fig, df, "logs_model_line")
    st.caption(
        "The chosen vehicle's bi-directional Willans line with its preset parameters, over the tractive power it "
        "needs on US06: battery power less HVAC against tractive power. A loaded trip draws each of its seconds "
        "over it, and the fit moves it."
    )
    st.stop()

settings = logs_view.settings()
sign, extra_mass = settings["sign"], float(settings["extra_mass_kg"])
vkey = logs_view.vehicle_key(settings["vehicle"])
vehicle = logs_view.vehicle_of(vkey)

with components.running(f"Reading {len(trips)} trip(s)…") as done:
    logs, errors = logs_view.read_all(trips, sign)
    done(f"{len(logs)} of {len(trips)} trip(s) read")
for name, message in errors.items():
    errors_slot.error(text.plain(logs_view.error_text(name, message)))
if logs_view.has_samples():
    st.caption(text.plain(logs_view.SAMPLE_CITATION))
if not logs:
    st.warning("None of the loaded files could be read: see the message beside the uploader.")
    st.stop()

signs = sorted({log.sign for log in logs})
st.caption("Battery sign: " + " · ".join(text.plain(s) for s in signs))

# ---- parameters ---------------------------------------------------------------------------------------------------

preset = logs_view.preset_params(vehicle)
autofit, autofit_note = logs_view.autofit_params(vehicle)
if logs_view.take_fit_request():  # the Fit button was clicked: fit now, where the running state shows
    with components.running(f"Fitting {len(logs)} trip(s): the fit, leave-one-trip-out and the bootstrap…") as done:
        report, fit_error, fit_state = logs_view.current_fit(trips, errors, sign, vkey, extra_mass)
        done("Fitted: see below" if report is not None else "The fit failed: see below")
else:
    report, fit_error, fit_state = logs_view.current_fit(trips, errors, sign, vkey, extra_mass)
sources = ["preset"] + (["autofit"] if autofit is not None else []) + (["fit"] if report is not None else [])
chosen = settings["source"] if settings["source"] in sources else "preset"
state.set_widget("w_logs_source", chosen)

st.subheader("Predict")
st.radio(
    "predict the trips with",
    sources,
    format_func=logs_view.SOURCES.get,
    key="w_logs_source",
    horizontal=True,
    on_change=lambda: state.set_log_setting("source", state.widget("w_logs_source")),
)
params = {"preset": preset, "autofit": autofit, "fit": report.fit.params if report is not None else None}[chosen]
params_label = logs_view.PARAMS_LABELS[chosen]
pt = params.powertrain
st.caption(
    f"{text.plain(vehicle.name)}: ME {100 * pt.marginal_efficiency:.2f} %, offset {pt.offset_w:.0f} W, accessory "
    f"{pt.accessory_w:.0f} W (measured HVAC comes on top), RF {100 * pt.regen_fraction:.1f} %, cold "
    f"{params.cold_w_per_k:.0f} W/K below {params.cold_reference_c:g} °C; test mass {vehicle.test_mass_kg:.0f} kg "
    f"+ {extra_mass:.0f} kg." + (f" {text.plain(autofit_note)}." if chosen == "autofit" else "")
)

predictions = logs_view.predict_all(trips, errors, sign, vkey, extra_mass, params)
table = logs_view.trips_table(predictions, logs)
summary = logs_view.error_summary(table)
m = st.columns(4)
m[0].metric("trips", f"{len(logs)}")
m[1].metric("median |energy error|", f"{summary['median_abs_pct']:.1f} %")
m[2].metric("p90 |energy error|", f"{summary['p90_abs_pct']:.1f} %")
m[3].metric("median R² of P_bat", f"{summary['median_r2']:.3f}")

names = list(predictions)
if settings.get("trip") in names:
    state.set_widget("w_logs_trip", settings["trip"])
trip_name = st.selectbox(
    "trip to plot",
    names,
    key="w_logs_trip",
    on_change=lambda: state.set_log_setting("trip", state.widget("w_logs_trip")),
)
by_name = {log.name: log for log in logs}
view = logs_view.trip_view(predictions[trip_name], by_name[trip_name], params)
trip_charts = logs_view.trip_figures(view, trip_name, vehicle.name, params_label)
components.chart(*trip_charts["logs_power"], "logs_power")
components.table(table, "logs_trips", decimals=3)
components.chart(*trip_charts["logs_willans"], "logs_willans")
st.caption(
    "Measured battery power less the measured HVAC power against the model's tractive power (road load, mass and "
    "grade from elevation). Above zero the line rises by 1/ME, below it by ME·RF; seconds at a stop draw the "
    "accessory load only. The dashed line adds the trip's mean cold term where the battery was below the "
    "reference temperature."
)

# ---- fit ----------------------------------------------------------------------------------------------------------

st.subheader("Fit the powertrain to the trips")
held = dict(settings.get("locks", {}))
f1, f2 = st.columns([3, 2])
state.set_widget("w_logs_locks", list(held))
lockable = logs_view.lock_labels()
f1.multiselect(
    "hold fixed (at the values the trips are predicted with above)",
    list(lockable),
    format_func=lockable.get,
    key="w_logs_locks",
    on_change=lambda: logs_view.set_locks(state.widget("w_logs_locks"), params),
    help="The fit leaves these at their value and fits the others (the CLI's --lock NAME=VALUE).",
)
state.set_widget("w_logs_regen_limit", settings.get("regen_limit", "none"))
f2.radio(
    "regen power limit",
    list(logs_view.REGEN_LIMIT_LABELS),
    format_func=logs_view.REGEN_LIMIT_LABELS.get,
    key="w_logs_regen_limit",
    on_change=lambda: state.set_log_setting("regen_limit", state.widget("w_logs_regen_limit")),
    help="A limit on the battery power regen brakes with: none, or fitted from the trips' hardest braking "
    "(the CLI's --regen-limit auto; every leave-one-out fit searches too).",
)
if held:
    st.caption(f"Held fixed: {text.plain(logs_view.locks_text(held))}.")
inputs = logs_view.fit_inputs(trips, errors, sign, vkey, extra_mass)
st.button(
    "Fit to these trips",
    key="w_logs_fit",
    type="primary",
    icon=":material/model_training:",
    on_click=logs_view.request_fit,
    args=(inputs,),
)
if fit_state == "stale":
    st.info("The trips or settings changed since the last fit: fit again to see it for these.")
elif fit_state == "none":
    st.caption(
        "Least squares on each second's battery power, with the parameter registry's hard limits as bounds; a trip "
        "whose data contradict themselves (heating at a warm ambient, HVAC above the battery's energy) is left "
        "out of the fit and still predicted. Intervals: a bootstrap over whole trips (seconds within a trip are "
        "not independent)."
    )
if fit_error is not None:
    st.error(f"No fit: {text.plain(fit_error)}")
if report is not None:
    loo = logs_view.loo_summary(report)
    k = st.columns(3)
    k[0].metric("leave-one-trip-out median |error|", f"{loo['median_abs_pct']:.1f} %")
    k[1].metric("leave-one-trip-out p90 |error|", f"{loo['p90_abs_pct']:.1f} %")
    k[2].metric("leave-one-trip-out median R²", f"{loo['median_r2']:.3f}")
    st.markdown(
        f"**Parameters** ({100 * report.level:.0f} % intervals from {report.resamples:d} bootstrap resamples of whole trips)"
        if report.intervals
        else f"**Parameters** (no intervals: {text.plain(report.to_dict()['intervals_note'])})"
    )
    components.table(logs_view.params_table(report, preset, autofit), "logs_params", decimals=3)
    st.caption(
        text.plain(autofit_note) + ". The EPA Auto-fit is matched to EPA's City and Highway tests (HVAC off, "
        "warm); the fit to the trips sees real roads, HVAC and cold."
    )
    for line in logs_view.bound_lines(report):
        st.caption(text.plain(line))
    if len(report.leave_one_out) < 2:
        st.caption("Leave-one-trip-out needs at least two trips in the fit.")
    st.markdown("**Leave one trip out**: each trip predicted by a fit to the others")
    components.table(logs_view.loo_table(report), "logs_loo", decimals=3)
    excluded = logs_view.excluded_table(report)
    if len(excluded):
        st.markdown(f"**Trips left out of the fit** ({len(excluded)}; still predicted above)")
        components.table(excluded, "logs_excluded")
    if st.button(
        "Use this fit on Tune",
        key="w_logs_use",
        icon=":material/tune:",
        help="Sets the Tune page's vehicle to the trips' vehicle and its ME, offset, accessory load and RF to this "
        "fit (the cold term has no place on EPA's warm tests).",
    ):
        state.set_vehicle(settings["vehicle"])
        state.set_params(report.fit.params.powertrain)
        state.set_message(
            "info",
            f"Opened from the Real-world logs page with the fit to {len(report.fit.trips_used)} trip(s) "
            f"(leave-one-trip-out median |error| {loo['median_abs_pct']:.1f} %).",
        )
        st.switch_page("pages/2_Tune.py")

# ---- cold ---------------------------------------------------------------------------------------------------------

st.subheader("Cold")
no_temp = [log.name for log in logs if log.temperature_c is None]
if report is not None:
    cold_params = report.fit.params
    components.chart(*logs_view.cold_figure(cold_params, logs, vehicle.name), "logs_cold")
    st.caption(
        f"The fitted cold term adds {cold_params.cold_w_per_k:.0f} W per kelvin of battery temperature below "
        f"{cold_params.cold_reference_c:g} °C (ambient temperature stands in where a log has no battery "
        "temperature); each diamond is a trip at its mean temperature with its mean extra power."
    )
else:
    st.caption(
        "The cold term adds k_cold watts per kelvin of battery temperature below a reference: fit to the trips to "
        "see it as a curve (the preset and the EPA Auto-fit are warm models, with none)."
    )
if no_temp:
    st.caption(f"No temperature in {', '.join(text.plain(n) for n in no_temp)}: the warm model is used there.")
