"""Session state shared by every page, and its mirror in the URL.

Every key is named here once. The canonical values live under keys that no
widget owns (Streamlit drops a widget's key when a page without that widget
runs), so a vehicle picked on one page is the vehicle on every page. The URL's
query parameters carry vehicle, cycle and parameters, so a link reproduces the
view; a malformed value falls back to the default with a visible notice.
"""

from __future__ import annotations

import math
from dataclasses import replace

import streamlit as st

from willans_core import (
    HARD_LIMITS,
    TUNED_PARAMETERS,
    CycleDataError,
    ParameterError,
    PowertrainParams,
    UnknownIdError,
    custom_vehicle,
    cycle_from_csv,
    cycle_ids,
    load_cycle,
    load_vehicle,
)
from willans_core.catalogue import catalogue_vehicle
from willans_core.cycles import BUILT_IN_CYCLES
from willans_core.units import MPS_PER_MPH
from willans_core.vehicles import CATALOGUE_ID_PREFIX, DEFAULT_CHARGE_EFFICIENCY

#: Charging efficiencies a user may set for catalogue vehicles.
CHARGE_RANGE = (0.5, 1.0)

# ---- keys ---------------------------------------------------------------------------------------------------------
VEHICLE = "wl_vehicle_id"
CYCLE = "wl_cycle_id"
PARAMS = "wl_params"  # dict of PowertrainParams fields (SI)
LOCKS = "wl_locks"  # set of locked parameter names
CUSTOM = "wl_custom_vehicle"  # dict of custom-vehicle inputs
UPLOAD = "wl_uploaded_cycle"  # (file name, bytes) of the user's cycle
NOTICES = "wl_notices"  # messages to show once (URL fallbacks)
INITIALISED = "wl_initialised"
FIT_MESSAGE = "wl_fit_message"
CHARGE = "wl_catalogue_charge_efficiency"  # charging efficiency used for EPA catalogue vehicles
# The Tune page's in-browser panel (ui/tune_component): its widget key, and what it was sent and shows.
TUNE_WIDGET = "w_tune"
TUNE_LIVE = "wl_tune_live"  # the panel has sent a value this page visit
TUNE_APPLIED = "wl_tune_applied_seq"  # seq of the last value applied
TUNE_SENT = "wl_tune_sent"  # parameters, locks and revision in the panel's arguments
TUNE_SHOWN = "wl_tune_shown"  # (parameters, locks) the panel shows
LAST_REGEN_LIMIT = "wl_last_regen_limit_w"  # the finite regen limit "no regen power limit" replaced

DEFAULT_VEHICLE = "bmw-i3-2017"
DEFAULT_CYCLE = "udds"
CUSTOM_ID = "custom"
UPLOAD_ID = "upload"

#: Custom-vehicle inputs and their defaults (a mid-size EV, EPA units).
CUSTOM_DEFAULTS = {
    "name": "My EV",
    "a_lbf": 30.0,
    "b_lbf_per_mph": 0.2,
    "c_lbf_per_mph2": 0.018,
    "test_mass_kg": 1800.0,
    "energy_unit": "MPGe",
    "city": 150.0,
    "highway": 130.0,
    "charge_mode": "efficiency",
    "charge_efficiency": DEFAULT_CHARGE_EFFICIENCY,
    "usable_kwh": 60.0,
    "recharge_ac_kwh": 68.0,
}

#: URL value of ``max_regen_kw`` for "no regen power limit".
NO_LIMIT = "none"
#: URL query parameter -> (PowertrainParams field, factor from URL unit to SI).
URL_PARAMS = {
    "me": ("marginal_efficiency", 1.0),
    "offset_w": ("offset_w", 1.0),
    "accessory_w": ("accessory_w", 1.0),
    "rf": ("regen_fraction", 1.0),
    "cutoff_mph": ("cutoff_mps", MPS_PER_MPH),
    "max_regen_kw": ("max_regen_w", 1000.0),
}


def init() -> None:
    """Set defaults on a session's first run, reading the URL's query parameters."""
    ss = st.session_state
    if ss.get(INITIALISED):
        return
    ss[NOTICES] = []
    ss[LOCKS] = set()
    ss[CUSTOM] = dict(CUSTOM_DEFAULTS)
    query = st.query_params
    vehicle_id = _id_from_link("vehicle", query.get("vehicle"), _is_vehicle, DEFAULT_VEHICLE)
    if query.get("cycle") == UPLOAD_ID:
        ss[NOTICES].append(
            "The link was made with an uploaded cycle, which a link cannot carry: upload the file again on the "
            f"Vehicle & cycle page. Showing {DEFAULT_CYCLE} meanwhile."
        )
        cycle_id = DEFAULT_CYCLE
    else:
        cycle_id = _id_from_link("cycle", query.get("cycle"), lambda c: c in cycle_ids(), DEFAULT_CYCLE)
    ss[VEHICLE] = vehicle_id
    ss[CYCLE] = cycle_id
    ss[CHARGE] = DEFAULT_CHARGE_EFFICIENCY
    if "charge_eff" in query:
        value = _number_from_link(
            "charge_eff", query.get("charge_eff"), *CHARGE_RANGE, using=f"{DEFAULT_CHARGE_EFFICIENCY:g}"
        )
        if value is not None:
            ss[CHARGE] = value
    params = load_vehicle(vehicle_id).preset.as_dict()
    for key, (name, factor) in URL_PARAMS.items():
        if key not in query:
            continue
        text = query.get(key)
        if name == "max_regen_w" and str(text).strip().lower() == NO_LIMIT:
            params[name] = math.inf
            continue
        low, high = (limit / factor for limit in HARD_LIMITS[name])
        positive = name == "max_regen_w"
        allowed = f"a positive number or {NO_LIMIT!r}" if positive else None
        value = _number_from_link(key, text, low, high, using="the preset value", allowed=allowed, positive=positive)
        if value is not None:
            params[name] = value * factor
    ss[PARAMS] = params
    ss[INITIALISED] = True


def _number_from_link(
    key: str, text, low: float, high: float, *, using: str, allowed: str | None = None, positive: bool = False
) -> float | None:
    """The link's number if it is finite and in [low, high] (and > 0 if ``positive``), else None with a notice."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if math.isfinite(value) and low <= value <= high and (value > 0 or not positive):
        return value
    allowed = allowed or f"{low:g} to {high:g}"
    st.session_state[NOTICES].append(
        f"The link's {key}={str(text)[:40]!r} is not valid (allowed {allowed}); using {using}."
    )
    return None


def _is_vehicle(value: str) -> bool:
    try:
        load_vehicle(value)
    except UnknownIdError:
        return False
    return True


def _id_from_link(kind: str, value: str | None, known, default: str) -> str:
    """The link's id if it is known, else the default with a notice naming the bad value."""
    if value is None or known(value):
        return default if value is None else value
    st.session_state[NOTICES].append(
        f"The link's {kind} {value[:60]!r} is not known; showing {default} instead. "
        f"Pick a {kind} on the Vehicle & cycle page (its list shows every known {kind})."
    )
    return default


def sync_url() -> None:
    """Write vehicle, cycle and parameters into the URL's query parameters."""
    ss = st.session_state
    p = ss[PARAMS]
    wanted = {"vehicle": ss[VEHICLE], "cycle": ss[CYCLE]}
    for key, (name, factor) in URL_PARAMS.items():
        value = p[name] / factor
        wanted[key] = f"{value:.6g}" if math.isfinite(value) else NO_LIMIT
    if is_catalogue(ss[VEHICLE]):
        wanted["charge_eff"] = f"{ss[CHARGE]:.6g}"
    current = {k: st.query_params.get(k) for k in wanted}
    if current != wanted or set(st.query_params.keys()) - set(wanted):
        st.query_params.from_dict(wanted)


def pop_notices() -> list[str]:
    """Messages to show once (and then forget)."""
    notices = st.session_state.get(NOTICES, [])
    st.session_state[NOTICES] = []
    return notices


# ---- current selections -------------------------------------------------------------------------------------------


def vehicle_id() -> str:
    return st.session_state[VEHICLE]


def set_vehicle(new_id: str) -> None:
    """Choose a vehicle; parameters go to its preset."""
    ss = st.session_state
    if new_id == ss[VEHICLE]:
        return
    ss[VEHICLE] = new_id
    ss[PARAMS] = current_vehicle().preset.as_dict()
    ss.pop(FIT_MESSAGE, None)


def current_vehicle():
    """The selected vehicle (a built-in one, or the custom one from its inputs)."""
    ss = st.session_state
    if ss[VEHICLE] == CUSTOM_ID:
        vehicle, _error = build_custom_vehicle(ss[CUSTOM])
        if vehicle is not None:
            return vehicle
        ss[VEHICLE] = DEFAULT_VEHICLE
    if is_catalogue(ss[VEHICLE]):
        return catalogue_vehicle(ss[VEHICLE], charge_efficiency=ss[CHARGE])
    return load_vehicle(ss[VEHICLE])


def is_catalogue(vehicle_id: str) -> bool:
    """True for an EPA Test Car List catalogue vehicle (not a thesis or custom one)."""
    return vehicle_id.startswith(CATALOGUE_ID_PREFIX)


def set_charge_efficiency(value: float) -> None:
    """Charging efficiency for catalogue vehicles (the Test Car List gives none)."""
    st.session_state[CHARGE] = float(value)


def build_custom_vehicle(inputs: dict):
    """(Vehicle, None) from custom inputs, or (None, message) when they are invalid."""
    try:
        if inputs["charge_mode"] == "energies":
            from willans_core.vehicles import charge_efficiency_from_energies

            eff = charge_efficiency_from_energies(float(inputs["usable_kwh"]), float(inputs["recharge_ac_kwh"]))
        else:
            eff = float(inputs["charge_efficiency"])
        energy = {}
        if inputs["energy_unit"] == "MPGe":
            energy = {"city_mpge": inputs["city"], "highway_mpge": inputs["highway"]}
        else:
            energy = {"city_dc_wh_per_mi": inputs["city"], "highway_dc_wh_per_mi": inputs["highway"]}
        vehicle = custom_vehicle(
            name=str(inputs["name"])[:80] or "Custom vehicle",
            test_mass_kg=float(inputs["test_mass_kg"]),
            a_lbf=float(inputs["a_lbf"]),
            b_lbf_per_mph=float(inputs["b_lbf_per_mph"]),
            c_lbf_per_mph2=float(inputs["c_lbf_per_mph2"]),
            charge_efficiency=eff,
            vehicle_id=CUSTOM_ID,
            **energy,
        )
    except (ParameterError, ValueError, TypeError, KeyError) as exc:
        return None, str(exc)
    return vehicle, None


def cycle_id() -> str:
    return st.session_state[CYCLE]


def set_cycle(new_id: str) -> None:
    st.session_state[CYCLE] = new_id


def current_cycle():
    """The selected cycle (built-in, or the uploaded one)."""
    ss = st.session_state
    if ss[CYCLE] == UPLOAD_ID and ss.get(UPLOAD):
        name, data = ss[UPLOAD]
        try:
            return cycle_from_csv(data, name=name)
        except CycleDataError:
            ss[CYCLE] = DEFAULT_CYCLE
    if ss[CYCLE] not in BUILT_IN_CYCLES:
        ss[CYCLE] = DEFAULT_CYCLE
    return load_cycle(ss[CYCLE])


def current_params() -> PowertrainParams:
    """The current parameter set (falls back to the preset if the stored one is invalid)."""
    try:
        return PowertrainParams(**st.session_state[PARAMS])
    except (ParameterError, TypeError):
        preset = current_vehicle().preset
        st.session_state[PARAMS] = preset.as_dict()
        return preset


def set_params(params: PowertrainParams) -> None:
    """Set the parameters; an earlier Auto-fit or reset message no longer describes them and goes."""
    st.session_state[PARAMS] = params.as_dict()
    st.session_state.pop(FIT_MESSAGE, None)


def update_param(name: str, value: float) -> None:
    """Set one parameter (validated by PowertrainParams)."""
    params = replace(current_params(), **{name: value})
    set_params(params)


def locks() -> set:
    return st.session_state[LOCKS]


def locked_values() -> dict:
    p = current_params()
    return {name: getattr(p, name) for name in TUNED_PARAMETERS if name in locks()}


def slug() -> str:
    """File-name part naming the current vehicle and cycle."""
    return f"{vehicle_id()}_{cycle_id()}".replace("/", "-")
