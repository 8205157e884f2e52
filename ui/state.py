"""Session state shared by every page, and its mirror in the URL.

Every key is named here once. The canonical values live under keys that no
widget owns (Streamlit drops a widget's key when a page without that widget
runs), so a vehicle picked on one page is the vehicle on every page. The URL's
query parameters carry vehicle, cycle and parameters, so a link reproduces the
view; a malformed value falls back to the default with a visible notice.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import replace

import streamlit as st

from willans_core import (
    TUNED_PARAMETERS,
    CycleDataError,
    ParameterError,
    PowertrainParams,
    UnknownIdError,
    custom_vehicle,
    cycle_from_csv,
    cycle_ids,
    limits,
    load_cycle,
    load_vehicle,
    vehicle_ids,
)
from willans_core import params as params_registry
from willans_core.catalogue import catalogue_vehicle
from willans_core.cycles import BUILT_IN_CYCLES
from willans_core.vehicles import CATALOGUE_ID_PREFIX, DEFAULT_CHARGE_EFFICIENCY, check_road_load_positive

#: Charging efficiencies a user may set for catalogue vehicles.
CHARGE_RANGE = (0.5, 1.0)

# ---- keys ---------------------------------------------------------------------------------------------------------
VEHICLE = "wl_vehicle_id"
CYCLE = "wl_cycle_id"
PARAMS = "wl_params"  # dict of PowertrainParams fields (SI)
LOCKS = "wl_locks"  # set of locked parameter names
CUSTOM = "wl_custom_vehicle"  # dict of the custom-vehicle inputs in use (always valid)
CUSTOM_ERROR = "wl_custom_error"  # why the last submitted custom inputs were not used (None when they were)
UPLOAD = "wl_uploaded_cycle"  # (file name, bytes) of the user's cycle
NOTICES = "wl_notices"  # messages to show once (URL fallbacks)
NOTICES_SHOWN = "wl_notices_shown"  # the ones this run shows
INITIALISED = "wl_initialised"
FIT_MESSAGE = "wl_fit_message"
LOCK_CARRY = "wl_lock_carry"  # (previous vehicle's name, locks) kept when the vehicle changed, until answered
MESSAGE_WHILE_ALL_LOCKED = "wl_fit_message_while_all_locked"  # the message holds only while all four are locked
CHARGE = "wl_catalogue_charge_efficiency"  # charging efficiency used for EPA catalogue vehicles
# The Tune page's in-browser panel (ui/tune_component): its widget key, and what it was sent and shows.
TUNE_WIDGET = "w_tune"
TUNE_LIVE = "wl_tune_live"  # the panel has sent a value this page visit
TUNE_APPLIED = "wl_tune_applied_seq"  # seq of the last value applied
TUNE_SENT = "wl_tune_sent"  # parameters, locks and revision in the panel's arguments
#: Revision of the parameters and locks set on the server (Auto-fit, reset, a saved tuning, a link, a vehicle
#: change, a lock change): bumped at every such write, never by a value the panel sent. The panel shows the
#: server's values whenever it changes, even when they equal values the panel was sent before.
PARAMS_REV = "wl_params_rev"
LAST_REGEN_LIMIT = "wl_last_regen_limit_w"  # the finite regen limit "no regen power limit" replaced
AUTOFIT_REQUEST = "wl_autofit_requested"  # Auto-fit was clicked: the page body runs it, with a running state
FIRST_RUN = "wl_first_run"  # this run is the session's first, in a browser (ui.components.rest_of_page)
REPORT_ZIP = "wl_report_zip"  # (view fingerprint, ZIP bytes, image count) of the ZIP prepared on the Report page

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
NO_LIMIT = params_registry.NO_LIMIT


def first_run() -> bool:
    """This run is the session's first, in a browser: the first page a new visitor opens."""
    return bool(st.session_state.get(FIRST_RUN))


def init() -> None:
    """Set defaults on a session's first run, reading the URL's query parameters."""
    ss = st.session_state
    if ss.get(INITIALISED):
        ss[FIRST_RUN] = False
        return
    # Streamlit's web client sends its locale with every run; a session without one (a unit test's AppTest)
    # has no browser to say when a chart is drawn, so nothing on its pages waits for that.
    ss[FIRST_RUN] = st.context.locale is not None
    ss[NOTICES] = []
    ss[LOCKS] = set()
    ss[CUSTOM] = dict(CUSTOM_DEFAULTS)
    ss[CUSTOM_ERROR] = None
    query = st.query_params
    link_params_apply = True
    if query.get("vehicle") == CUSTOM_ID:
        inputs, error = custom_from_link(query.get("custom"))
        if error is None:
            ss[CUSTOM] = inputs
            vehicle_id = CUSTOM_ID
        else:
            ss[NOTICES].append(
                f"The link names a custom vehicle, but {error}. Showing {DEFAULT_VEHICLE} with its own preset: none "
                "of the link's parameters were applied to it. Define the vehicle on the Vehicle & cycle page."
            )
            vehicle_id, link_params_apply = DEFAULT_VEHICLE, False
    else:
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
    if link_params_apply and any(spec.url_key in query for spec in params_registry.REGISTRY):
        params = current_vehicle().preset.as_dict()  # the link says which parameters: no opening fit
    else:
        _open_params(current_vehicle())
        params = dict(ss[PARAMS])
    for spec in params_registry.REGISTRY:  # URL keys and units come from the parameter registry
        if spec.url_key not in query or not link_params_apply:
            continue
        text = query.get(spec.url_key)
        try:
            params[spec.name] = spec.from_public(text, source=f"link's {spec.url_key}")
        except ParameterError:
            ss[NOTICES].append(
                f"The link's {spec.url_key}={str(text)[:40]!r} is not valid (allowed {spec.allowed_text}); "
                "using the preset value."
            )
    ss[PARAMS] = params
    if "locks" in query and link_params_apply:
        ss[LOCKS] = _locks_from_link(query.get("locks"))
    ss[PARAMS_REV] = 1
    ss[INITIALISED] = True
    from ui import page_inputs  # single pages' inputs in the link (Label & range, Compare)

    page_inputs.read_link()


def custom_from_link(text) -> tuple[dict, str | None]:
    """Custom-vehicle inputs from a link's ``custom`` value (JSON), or (defaults, why not)."""
    if not text:
        return dict(CUSTOM_DEFAULTS), "the link carries no vehicle data"
    try:
        data = limits.loads_json(str(text), what="its vehicle data", max_chars=limits.MAX_LINK_JSON_CHARS)
    except ParameterError as exc:
        return dict(CUSTOM_DEFAULTS), str(exc)
    if not isinstance(data, dict):
        return dict(CUSTOM_DEFAULTS), "its vehicle data are not readable"
    inputs = dict(CUSTOM_DEFAULTS)
    for key, default in CUSTOM_DEFAULTS.items():
        if (
            key in data
            and isinstance(data[key], type(default))
            or (
                key in data
                and isinstance(default, float)
                and isinstance(data[key], int)
                and not isinstance(data[key], bool)
            )
        ):
            inputs[key] = data[key]
    _vehicle, error = build_custom_vehicle(inputs)
    if error is not None:
        return dict(CUSTOM_DEFAULTS), f"its vehicle data are not valid ({error})"
    return inputs, None


def custom_link_value(inputs: dict) -> str:
    """The custom-vehicle inputs as a link value (compact JSON)."""
    return json.dumps(inputs, separators=(",", ":"), sort_keys=True)


def _locks_from_link(text) -> set:
    by_url = params_registry.BY_URL
    names = set()
    bad = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        spec = by_url.get(part)
        if spec is not None and spec.tuned:
            names.add(spec.name)
        else:
            bad.append(part[:20])
    if bad:
        allowed = ", ".join(p.url_key for p in params_registry.REGISTRY if p.tuned)
        st.session_state[NOTICES].append(
            f"The link's locks name {', '.join(map(repr, bad))}, which cannot be locked (allowed: {allowed}); "
            "the other locks were kept."
        )
    return names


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
    for spec in params_registry.REGISTRY:
        value = spec.to_public(p[spec.name])
        wanted[spec.url_key] = NO_LIMIT if value is None else f"{value:.6g}"
    if is_catalogue(ss[VEHICLE]):
        wanted["charge_eff"] = f"{ss[CHARGE]:.6g}"
    if ss[VEHICLE] == CUSTOM_ID:
        wanted["custom"] = custom_link_value(ss[CUSTOM])
    if ss[LOCKS]:
        wanted["locks"] = ",".join(params_registry.PARAMS[n].url_key for n in TUNED_PARAMETERS if n in ss[LOCKS])
    from ui import page_inputs

    wanted.update(page_inputs.url_values())
    current = {k: st.query_params.get(k) for k in wanted}
    if current != wanted or set(st.query_params.keys()) - set(wanted):
        st.query_params.from_dict(wanted)


def add_notice(text: str) -> None:
    """A message to show once at the top of the next page drawn."""
    st.session_state.setdefault(NOTICES, []).append(text)


def pop_notices() -> list[str]:
    """Messages to show once (and then forget)."""
    notices = st.session_state.get(NOTICES, [])
    st.session_state[NOTICES] = []
    st.session_state[NOTICES_SHOWN] = list(notices)
    return notices


def show_notices_again() -> None:
    """Show this run's notices on the next run too: the run that draws the rest of a session's first page
    (``ui.components.rest_of_page``) would otherwise take them off the page a second after they appeared."""
    st.session_state[NOTICES] = st.session_state.get(NOTICES_SHOWN, []) + st.session_state.get(NOTICES, [])


# ---- current selections -------------------------------------------------------------------------------------------


def vehicle_id() -> str:
    return st.session_state[VEHICLE]


def set_vehicle(new_id: str) -> None:
    """Choose a vehicle; parameters go to its preset, or for a catalogue vehicle to its Auto-fit.

    Catalogue vehicles have no tuned values of their own, and their preset (the middle of the
    plausible ranges) lands far from EPA (24 % for some), so they open at the Auto-fit result, with a
    message saying so, or what to try when no exact fit exists.
    """
    ss = st.session_state
    if new_id == ss[VEHICLE]:
        return
    previous = current_vehicle().name
    ss[VEHICLE] = new_id
    ss.pop(FIT_MESSAGE, None)
    _open_params(current_vehicle())
    # Locks stay with the user, not the vehicle: say so, with a way back (ui.components.lock_carry_over).
    ss[LOCK_CARRY] = (previous, sorted(ss[LOCKS])) if ss[LOCKS] else None


def _open_params(vehicle) -> None:
    ss = st.session_state
    bump_revision()
    ss[PARAMS] = vehicle.preset.as_dict()
    if not is_catalogue(vehicle.vehicle_id):
        return
    from ui import services  # the service module (imports this module's neighbours only)

    result = services.opening_fit(vehicle)
    ss[PARAMS] = result.params.as_dict()  # exact or, failing that, the closest fit: far nearer EPA than the preset
    from ui import fit_messages

    ss[FIT_MESSAGE] = fit_messages.opening_message(result, vehicle.charge_efficiency)


def current_vehicle():
    """The selected vehicle (a built-in one, or the custom one in use). Reads state, never writes it."""
    ss = st.session_state
    if ss[VEHICLE] == CUSTOM_ID:
        return _custom_vehicle(ss[CUSTOM])
    if is_catalogue(ss[VEHICLE]):
        return catalogue_vehicle(ss[VEHICLE], charge_efficiency=ss[CHARGE])
    return load_vehicle(ss[VEHICLE])


def compared_vehicle(vehicle_id: str, current):
    """A vehicle Compare lists, by id: ``current`` (the vehicle in use, also a custom one) for its own id, a
    catalogue vehicle at the charging efficiency set, or a thesis vehicle; None for any other id."""
    if vehicle_id == st.session_state[VEHICLE]:
        return current
    if is_catalogue(vehicle_id):
        return catalogue_vehicle(vehicle_id, charge_efficiency=st.session_state[CHARGE])
    if vehicle_id in vehicle_ids():
        return load_vehicle(vehicle_id)
    return None


def is_catalogue(vehicle_id: str) -> bool:
    """True for an EPA Test Car List catalogue vehicle (not a thesis or custom one)."""
    return vehicle_id.startswith(CATALOGUE_ID_PREFIX)


def set_charge_efficiency(value: float) -> None:
    """Charging efficiency for catalogue vehicles (the Test Car List gives none)."""
    st.session_state[CHARGE] = float(value)


def _custom_vehicle(inputs: dict):
    vehicle, error = build_custom_vehicle(inputs)
    if vehicle is None:  # cannot happen: only valid inputs are put in use (submit_custom)
        raise ParameterError(f"the custom vehicle in use is not valid: {error}")
    return vehicle


def submit_custom(inputs: dict) -> str | None:
    """Use the custom vehicle the user submitted, or keep the current vehicle and return why not.

    Invalid inputs change nothing in use: the vehicle, its parameters and the previous custom
    vehicle stay; the form keeps every typed value (its widgets hold them) and shows the error.
    """
    vehicle, error = build_custom_vehicle(inputs)
    ss = st.session_state
    ss[CUSTOM_ERROR] = error
    if error is not None:
        return error
    ss[CUSTOM] = dict(inputs)
    ss[VEHICLE] = CUSTOM_ID
    ss[PARAMS] = vehicle.preset.as_dict()
    bump_revision()
    ss.pop(FIT_MESSAGE, None)
    return None


def custom_inputs() -> dict:
    """The custom-vehicle inputs in use."""
    return dict(st.session_state[CUSTOM])


def custom_error() -> str | None:
    """Why the last submitted custom vehicle was not used, if it was not."""
    return st.session_state.get(CUSTOM_ERROR)


def build_custom_vehicle(inputs: dict):
    """(Vehicle, None) from custom inputs, or (None, message) when they are invalid."""
    try:
        check_road_load_positive(inputs["a_lbf"], inputs["b_lbf_per_mph"], inputs["c_lbf_per_mph2"])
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
    """The selected cycle (built-in, or the uploaded one). Reads state, never writes it."""
    ss = st.session_state
    if ss[CYCLE] == UPLOAD_ID and ss.get(UPLOAD):
        name, data = ss[UPLOAD]
        try:
            return cycle_from_csv(data, name=name)
        except CycleDataError:
            pass  # stored uploads were checked when uploaded; repair() puts the default back
    return load_cycle(ss[CYCLE] if ss[CYCLE] in BUILT_IN_CYCLES else DEFAULT_CYCLE)


def repair() -> None:
    """Bring stored selections back to valid ones (the single writer; getters only read)."""
    ss = st.session_state
    if ss[CYCLE] == UPLOAD_ID and ss.get(UPLOAD):
        name, data = ss[UPLOAD]
        try:
            cycle_from_csv(data, name=name)
        except CycleDataError:
            ss[CYCLE] = DEFAULT_CYCLE
            ss[NOTICES].append(f"The uploaded cycle can no longer be read; showing {DEFAULT_CYCLE} instead.")
    elif ss[CYCLE] not in BUILT_IN_CYCLES:
        ss[CYCLE] = DEFAULT_CYCLE
    try:
        PowertrainParams(**ss[PARAMS])
    except (ParameterError, TypeError):
        ss[PARAMS] = current_vehicle().preset.as_dict()
        bump_revision()


def current_params() -> PowertrainParams:
    """The current parameter set (the preset if the stored one is invalid). Reads state, never writes it."""
    try:
        return PowertrainParams(**st.session_state[PARAMS])
    except (ParameterError, TypeError):
        return current_vehicle().preset


def set_params(params: PowertrainParams, *, from_panel: bool = False) -> None:
    """Set the parameters; an earlier Auto-fit or reset message no longer describes them and goes.

    A write made on the server bumps the revision (the Tune panel then shows it); ``from_panel``: the value
    came from the panel, which shows it already.
    """
    st.session_state[PARAMS] = params.as_dict()
    st.session_state.pop(FIT_MESSAGE, None)
    if not from_panel:
        bump_revision()


def revision() -> int:
    """The revision of the parameters and locks set on the server (see ``PARAMS_REV``)."""
    return st.session_state.get(PARAMS_REV, 0)


def bump_revision() -> int:
    """A server-side write of parameters or locks: the Tune panel shows the state at its next draw."""
    st.session_state[PARAMS_REV] = revision() + 1
    return st.session_state[PARAMS_REV]


def set_locks(names, *, from_panel: bool = False) -> None:
    """Set the locked parameters (a server-side change bumps the revision, as ``set_params``)."""
    st.session_state[LOCKS] = {n for n in names if n in TUNED_PARAMETERS}
    if len(st.session_state[LOCKS]) < len(TUNED_PARAMETERS) and st.session_state.pop(MESSAGE_WHILE_ALL_LOCKED, False):
        st.session_state.pop(FIT_MESSAGE, None)  # "all four are locked" is no longer true
    if not from_panel:
        bump_revision()


def update_param(name: str, value: float) -> None:
    """Set one parameter (validated by PowertrainParams)."""
    params = replace(current_params(), **{name: value})
    set_params(params)


def locks() -> set:
    return st.session_state[LOCKS]


def locked_values() -> dict:
    p = current_params()
    return {name: getattr(p, name) for name in TUNED_PARAMETERS if name in locks()}


def view_fingerprint() -> str:
    """What the figures of the current view depend on: vehicle (custom inputs, charging efficiency), cycle (an
    uploaded file's name and bytes) and parameters, as one string. Equal strings mean the same figures."""
    ss = st.session_state
    upload = ss.get(UPLOAD) if ss[CYCLE] == UPLOAD_ID else None
    parts = {
        "vehicle": ss[VEHICLE],
        "custom": ss[CUSTOM] if ss[VEHICLE] == CUSTOM_ID else None,
        "charge": ss[CHARGE] if is_catalogue(ss[VEHICLE]) else None,
        "cycle": ss[CYCLE],
        "upload": [upload[0], hashlib.sha256(upload[1]).hexdigest()] if upload else None,
        "params": current_params().as_dict(),
    }
    from ui import page_inputs  # the pages' own inputs (usable energy, what-ifs, Compare's list) shape figures too

    parts["page_inputs"] = page_inputs.url_values()
    return json.dumps(parts, sort_keys=True, default=str)


def request_autofit() -> None:
    """Ask for an Auto-fit (from the button's callback); the page body runs it where its running state shows."""
    st.session_state[AUTOFIT_REQUEST] = True


def take_autofit_request() -> bool:
    """True once after ``request_autofit`` (the request is consumed)."""
    return bool(st.session_state.pop(AUTOFIT_REQUEST, False))


def prepared_zip(fingerprint: str):
    """(ZIP bytes, image count) prepared for the view ``fingerprint``, or None; a ZIP of another view is dropped."""
    stored = st.session_state.get(REPORT_ZIP)
    if stored is None:
        return None
    if stored[0] != fingerprint:
        del st.session_state[REPORT_ZIP]  # never offered for another vehicle, cycle or parameter set
        return None
    return stored[1], stored[2]


def set_prepared_zip(fingerprint: str, data: bytes, images: int) -> None:
    st.session_state[REPORT_ZIP] = (fingerprint, data, images)


def slug_of(vehicle_name: str, cycle_id_: str) -> str:
    """File-name part naming a vehicle by its name (people's words, not its id) and a cycle."""
    return f"{vehicle_name}_{cycle_id_}".replace("/", "-")


def slug() -> str:
    """File-name part naming the current vehicle and cycle."""
    return slug_of(current_vehicle().name, cycle_id())


# ---- widget values and page messages: pages read and write session state only through these ----------------------


def widget(key: str, default=None):
    """A widget's (or a page's own) value in the session, or ``default``."""
    return st.session_state.get(key, default)


def set_widget(key: str, value) -> None:
    """Set a widget's value before it is drawn (or a page's own session value)."""
    st.session_state[key] = value


def default_widget(key: str, value) -> None:
    """Give a widget its first value; a value the user typed is kept."""
    st.session_state.setdefault(key, value)


def widget_values(defaults: dict) -> list:
    """Give each widget of ``defaults`` (key -> first value) its first value, keep what the user set, and return
    the current values in order: for a page that reads its controls before it draws them, under a chart."""
    for key, value in defaults.items():
        default_widget(key, value)
    return [st.session_state[key] for key in defaults]


def has_widget(key: str) -> bool:
    return key in st.session_state


def pop_value(key: str, default=None):
    """Take a one-time value (a pending confirmation, an undo) out of the session."""
    return st.session_state.pop(key, default)


def message():
    """The (kind, text) message of the last Auto-fit, reset or refused input, or None."""
    return st.session_state.get(FIT_MESSAGE)


def set_message(kind: str, text: str, *, while_all_locked: bool = False) -> None:
    """Show ``text`` above the Tune panel; ``while_all_locked``: only as long as all four parameters stay locked."""
    st.session_state[FIT_MESSAGE] = (kind, text)
    st.session_state[MESSAGE_WHILE_ALL_LOCKED] = while_all_locked


def charge_efficiency() -> float:
    """Charging efficiency used for EPA catalogue vehicles."""
    return st.session_state[CHARGE]


def creator_id() -> str:
    """Who saves a tuning, for the per-visitor limit: a hash of this browser session's id (never the id itself,
    which with the page's XSRF token would let another visitor upload into this session)."""
    from streamlit.runtime.scriptrunner import get_script_run_ctx

    ctx = get_script_run_ctx()
    session = ctx.session_id if ctx is not None else "no-session"
    return hashlib.sha256(f"willans-tunings:{session}".encode()).hexdigest()[:20]


def uploaded_cycle():
    """(file name, bytes) of the uploaded cycle, or None."""
    return st.session_state.get(UPLOAD)


def set_uploaded_cycle(name: str, data: bytes) -> None:
    st.session_state[UPLOAD] = (name, data)


# ---- real-world logs (pages/9_Real_world_logs.py) -----------------------------------------------------------------

LOG_FILES = "wl_log_files"  # {file name: bytes} of the trips loaded on the logs page (uploads and samples)
LOG_SETTINGS = "wl_log_settings"  # {"vehicle", "extra_mass_kg", "sign"} of the logs page
LOG_FIT = "wl_log_fit_inputs"  # what the last Fit click fitted (the fit is shown while the inputs stay the same)


def log_files() -> dict:
    """The loaded trips, {file name: bytes}, in the order they were added."""
    return dict(st.session_state.get(LOG_FILES, {}))


def set_log_files(files: dict) -> None:
    st.session_state[LOG_FILES] = dict(files)


def log_settings(defaults: dict) -> dict:
    """The logs page's settings (``defaults`` where none were set)."""
    return {**defaults, **st.session_state.get(LOG_SETTINGS, {})}


def set_log_setting(key: str, value) -> None:
    st.session_state[LOG_SETTINGS] = {**st.session_state.get(LOG_SETTINGS, {}), key: value}


def log_fit_inputs():
    """The inputs of the last requested logs fit, or None."""
    return st.session_state.get(LOG_FIT)


def set_log_fit_inputs(inputs) -> None:
    st.session_state[LOG_FIT] = inputs
