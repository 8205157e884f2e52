"""The real-world-logs page's services: the loaded trips, cached reads, predictions and fits, and their tables.

Trips are kept in the session as ``{file name: bytes}`` (ui.state); every computation is cached by the
files' content (a SHA-256 digest) and the settings, so a rerun, a move to another page and back, or the
Report page reuse what was computed. Physics comes from ``willans_core.logs``, ``logfit`` and ``logplot``;
this module only shapes results into tables and picks the parameters.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
import streamlit as st

from ui import services, state, text
from willans_core import CycleDataError, FitError, ParameterError, limits
from willans_core.assets import ASSETS_DIR
from willans_core.catalogue import catalogue_vehicle
from willans_core.logfit import (
    EXTRA_MASS_LIMITS_KG,
    INTERVAL_LEVEL,
    LOG_PARAMETERS,
    LogParams,
    LogsFitReport,
    TripPrediction,
    fit_logs,
    predict_trip,
)
from willans_core.logplot import (
    cold_curve_kw,
    fitted_lines_kw,
    mean_cold_w,
    operating_points,
    trip_temperature_c,
)
from willans_core.logs import SIGN_CHOICES, TripLog, read_log
from willans_core.params import PARAMS
from willans_core.units import MPS_PER_KMH
from willans_core.vehicles import load_vehicle

#: The shipped TUM trips (assets/real_world/tum_bmw_i3, PROVENANCE.md there).
SAMPLE_DIR = ASSETS_DIR / "real_world" / "tum_bmw_i3"
#: The sample trips one click loads: two summer and two winter trips of the 1 Hz files.
SAMPLE_TRIPS = ("TripA01.csv", "TripA02.csv", "TripB03.csv", "TripB05.csv")
#: The dataset's citation (shown wherever its trips are).
SAMPLE_CITATION = (
    "Sample trips: M. Steinstraeter, J. Buberger, D. Trifonov, 'Battery and Heating Data in Real Driving Cycles', "
    "TUM, IEEE DataPort 2020, DOI 10.21227/6jr9-5235."
)
#: The TUM car: the 2014 BMW i3 BEV of the EPA Test Car List.
DEFAULT_VEHICLE = "epa-2014-bmx-vx51000-0"
DEFAULT_SETTINGS = {"vehicle": DEFAULT_VEHICLE, "extra_mass_kg": 0.0, "sign": "auto", "source": "preset"}
SIGN_LABELS = {
    "auto": "detect from the data",
    "discharge_positive": "current (or power) is positive while discharging",
    "discharge_negative": "current (or power) is negative while discharging",
}
#: Which parameters predict the trips.
SOURCES = {
    "preset": "the vehicle's preset (thesis values for a thesis vehicle)",
    "autofit": "the EPA-based Auto-fit of this vehicle",
    "fit": "the fit to these trips",
}
#: Upload types the uploader accepts.
UPLOAD_TYPES = ["csv", "tsv", "txt"]
#: The most trips a session keeps at once (the fit handles more; a browser session need not).
MAX_TRIPS = limits.MAX_LOG_TRIPS
#: Parameters of the tables: label, unit, factor from SI.
_SHOWN = {
    **{
        name: (PARAMS[name].display_label, PARAMS[name].display_unit, PARAMS[name].display_factor)
        for name in LOG_PARAMETERS
        if name in PARAMS
    },
    "cold_w_per_k": ("cold loss k_cold", "W/K", 1.0),
}


def digest(data: bytes) -> str:
    """The content key of a file (SHA-256)."""
    return hashlib.sha256(data).hexdigest()


# ---- the loaded trips ---------------------------------------------------------------------------------------------


def files() -> dict:
    """{file name: bytes} of the loaded trips."""
    return state.log_files()


def add_files(new: dict) -> list[str]:
    """Add trips; a name already loaded with other content gets " (2)", " (3)"... Returns notes of what was skipped."""
    current = files()
    notes = []
    for name, data in new.items():
        if any(current.get(n) == data for n in current):
            continue  # the same file again
        unique, k = name, 2
        while unique in current:
            unique, k = f"{name} ({k})", k + 1
        if len(current) >= MAX_TRIPS:
            notes.append(f"{name}: not loaded, at most {MAX_TRIPS} trips at once")
            continue
        held = sum(len(d) for d in current.values())
        if held + len(data) > limits.MAX_LOG_BYTES_PER_SESSION:
            mb = limits.MAX_LOG_BYTES_PER_SESSION / 2**20
            notes.append(f"{name}: not loaded, the loaded trips would pass {mb:.0f} MB; remove some first")
            continue
        current[unique] = data
    state.set_log_files(current)
    return notes


def replace_uploads(uploaded: dict) -> list[str]:
    """The uploader's files replace the trips it gave before (samples stay)."""
    before = set(settings().get("uploaded", []))
    kept = {n: d for n, d in files().items() if n not in before}
    state.set_log_files(kept)
    notes = add_files(uploaded)
    names = [n for n, d in files().items() if n not in kept and d in uploaded.values()]
    state.set_log_setting("uploaded", names)
    return notes


def load_samples() -> list[str]:
    """Add the shipped sample trips; returns notes (a sample missing from this installation)."""
    found, notes = {}, []
    for name in SAMPLE_TRIPS:
        path = SAMPLE_DIR / "1hz" / name
        try:
            found[name] = path.read_bytes()
        except OSError:
            notes.append(f"sample {name} is not in this installation ({path.name})")
    return notes + add_files(found)


def sample_available() -> bool:
    return all((SAMPLE_DIR / "1hz" / name).is_file() for name in SAMPLE_TRIPS)


def clear_files() -> None:
    """Forget every trip; the uploader gets a new key, so it starts empty too."""
    state.set_log_files({})
    state.set_log_setting("uploaded", [])
    state.set_log_setting("upload_round", int(settings().get("upload_round", 0)) + 1)
    state.set_log_fit_inputs(None)


def upload_key() -> str:
    """The uploader's widget key (a new one after "Remove all trips")."""
    return f"w_logs_upload_{int(settings().get('upload_round', 0))}"


_NOTES = "w_logs_notes"


def add_notes(notes: list[str]) -> None:
    """Messages for the page's next run (from a widget callback)."""
    if notes:
        state.set_widget(_NOTES, [*state.widget(_NOTES, []), *notes])


def pop_notes() -> list[str]:
    return state.pop_value(_NOTES, []) or []


def preset_params(vehicle) -> LogParams:
    """The vehicle's preset (thesis Table 4.6 for a thesis vehicle) as logged-drive parameters (no cold term)."""
    return LogParams(powertrain=vehicle.preset)


def has_samples() -> bool:
    """True when a loaded trip is one of the shipped TUM trips (their citation is shown)."""
    sample_digests = {_sample_digest(n) for n in SAMPLE_TRIPS}
    return any(digest(d) in sample_digests for d in files().values())


@st.cache_data(show_spinner=False)
def _sample_digest(name: str) -> str | None:
    try:
        return digest((SAMPLE_DIR / "1hz" / name).read_bytes())
    except OSError:
        return None


def settings() -> dict:
    return state.log_settings(DEFAULT_SETTINGS)


# ---- reading -----------------------------------------------------------------------------------------------------


@st.cache_data(show_spinner=False, max_entries=512)
def _read(name: str, key: str, sign: str, _data: bytes) -> tuple[TripLog | None, str | None]:
    """One trip read (cached by name, content digest and sign; the bytes themselves are not hashed)."""
    try:
        return read_log(_data, name=name, sign=sign), None
    except CycleDataError as exc:
        return None, str(exc)


def read_all(trips: dict, sign: str) -> tuple[list[TripLog], dict]:
    """(the trips that read, {file name: message} of those that did not)."""
    logs, errors = [], {}
    for name, data in trips.items():
        log, error = _read(name, digest(data), sign, data)
        if log is None:
            errors[name] = error
        else:
            logs.append(log)
    return logs, errors


def error_text(name: str, message: str) -> str:
    """Why a file was not loaded, naming the file once (the importer's messages start with its name)."""
    return f"Not loaded: {message}" if message.startswith(f"{name}:") else f"{name} was not loaded: {message}"


# ---- the vehicle -------------------------------------------------------------------------------------------------


def vehicle_key(vehicle_id: str) -> tuple:
    """What the logs' vehicle depends on: its id, the charging efficiency (catalogue) or the custom inputs."""
    if vehicle_id == state.CUSTOM_ID:
        return (vehicle_id, None, json.dumps(state.custom_inputs(), sort_keys=True))
    if state.is_catalogue(vehicle_id):
        return (vehicle_id, float(state.charge_efficiency()), None)
    return (vehicle_id, None, None)


def vehicle_of(key: tuple):
    vehicle_id, charge, custom = key
    if vehicle_id == state.CUSTOM_ID:
        vehicle, error = state.build_custom_vehicle(json.loads(custom))
        if vehicle is None:
            raise ParameterError(f"the custom vehicle is not valid: {error}")
        return vehicle
    if charge is not None:
        return catalogue_vehicle(vehicle_id, charge_efficiency=charge)
    return load_vehicle(vehicle_id)


def autofit_params(vehicle) -> tuple[LogParams | None, str]:
    """The EPA-based Auto-fit (City and Highway, the preset's cutoff and limit) as logged-drive parameters, and a
    sentence saying how exact it is (None and why when the vehicle has none)."""
    try:
        result = services.opening_fit(vehicle)
    except (FitError, ParameterError) as exc:
        return None, f"no EPA-based Auto-fit: {exc}"
    worst = max(abs(r) for r in result.residual_pct.values())
    how = "exact" if result.exact else f"closest, {worst:.1f} % from EPA"
    return LogParams(powertrain=result.params), f"EPA-based Auto-fit ({how}; {result.message})"


# ---- predictions and fits ----------------------------------------------------------------------------------------


def _trip_keys(trips: dict) -> tuple:
    return tuple((name, digest(data)) for name, data in trips.items())


@st.cache_data(show_spinner=False, max_entries=2048)
def _predict(
    name: str, key: str, sign: str, vkey: tuple, extra_mass_kg: float, params_json: str, _data: bytes
) -> TripPrediction:
    log, _error = _read(name, key, sign, _data)
    params = LogParams.from_dict(json.loads(params_json))
    return predict_trip(log, vehicle_of(vkey), params, extra_mass_kg=extra_mass_kg)


def params_json(params: LogParams) -> str:
    return json.dumps(params.to_dict(), sort_keys=True)


def predict_all(
    trips: dict, errors: dict, sign: str, vkey: tuple, extra_mass_kg: float, params: LogParams
) -> dict[str, TripPrediction]:
    """{file name: prediction} of every trip that read."""
    pj = params_json(params)
    return {
        name: _predict(name, digest(data), sign, vkey, float(extra_mass_kg), pj, data)
        for name, data in trips.items()
        if name not in errors
    }


#: How the fit treats the regen power limit: the core's ``regen_limit`` choices, in the page's words.
REGEN_LIMIT_LABELS = {
    "none": "no limit (the default)",
    "auto": "fit one where the trips ask for it",
}


def lock_labels() -> dict[str, str]:
    """The parameters a logs fit can hold fixed, by name: their label and unit."""
    return {name: f"{_SHOWN[name][0]} [{_SHOWN[name][1]}]" for name in LOG_PARAMETERS}


def lock_value(params: LogParams, name: str) -> float:
    """The value (SI) of ``name`` in ``params``: the value a lock holds it at."""
    return float(params.cold_w_per_k) if name == "cold_w_per_k" else float(getattr(params.powertrain, name))


def set_locks(names: list[str], params: LogParams) -> None:
    """Hold ``names`` fixed, each at its value in ``params`` (a lock kept from before keeps the value it had)."""
    held = dict(settings().get("locks", {}))
    state.set_log_setting("locks", {n: held.get(n, lock_value(params, n)) for n in LOG_PARAMETERS if n in names})


def locks_text(locks: dict[str, float]) -> str:
    """The held parameters and their values, in the page's units (empty when none is held)."""
    return ", ".join(f"{_SHOWN[n][0]} {_shown(n, v):.4g} {_SHOWN[n][1]}" for n, v in locks.items())


def fit_inputs(trips: dict, errors: dict, sign: str, vkey: tuple, extra_mass_kg: float) -> tuple:
    """What a fit depends on (its cache key, and what the page remembers a Fit click by): the trips, the sign, the
    vehicle, the extra mass, and the settings' held parameters and regen-limit choice."""
    opts = settings()
    locks = tuple(sorted((str(n), float(v)) for n, v in dict(opts.get("locks", {})).items()))
    regen = opts.get("regen_limit", "none")
    return (
        tuple(k for k in _trip_keys(trips) if k[0] not in errors),
        sign,
        vkey,
        float(extra_mass_kg),
        locks,
        regen if regen in REGEN_LIMIT_LABELS else "none",
    )


@st.cache_data(show_spinner=False, max_entries=64)
def _fit(inputs: tuple, _trips: dict) -> tuple[LogsFitReport | None, str | None]:
    keys, sign, vkey, extra_mass_kg, locks, regen_limit = inputs
    logs = [_read(name, key, sign, _trips[name])[0] for name, key in keys]
    try:
        return (
            fit_logs(
                logs, vehicle_of(vkey), extra_mass_kg=extra_mass_kg, locks=dict(locks) or None, regen_limit=regen_limit
            ),
            None,
        )
    except (FitError, ParameterError) as exc:
        return None, str(exc)


def fit(inputs: tuple, trips: dict) -> tuple[LogsFitReport | None, str | None]:
    """The fit of the trips in ``inputs`` (cached): (report, None) or (None, why not)."""
    return _fit(inputs, trips)


_FIT_REQUEST = "w_logs_fit_requested"


def request_fit(inputs: tuple) -> None:
    """The Fit button's callback: remember what to fit; the page fits on this run, with a running state."""
    state.set_log_fit_inputs(inputs)
    state.set_widget(_FIT_REQUEST, True)
    state.set_log_setting("source", "fit")  # the page predicts and plots with the fit once it is there


def take_fit_request() -> bool:
    return bool(state.pop_value(_FIT_REQUEST, False))


def current_fit(trips: dict, errors: dict, sign: str, vkey: tuple, extra_mass_kg: float):
    """(report or None, error or None, state): the fit asked for with these inputs, if it was asked for.

    ``state`` is "none" (never asked), "stale" (asked with other trips or settings) or "current".
    """
    inputs = fit_inputs(trips, errors, sign, vkey, extra_mass_kg)
    asked = state.log_fit_inputs()
    if asked is None:
        return None, None, "none"
    if asked != inputs:
        return None, None, "stale"
    report, error = fit(inputs, trips)
    return report, error, "current"


# ---- tables ------------------------------------------------------------------------------------------------------


def trips_table(predictions: dict[str, TripPrediction], logs: list[TripLog]) -> pd.DataFrame:
    """Per trip: file, distance, measured and predicted energy, error, per-second R² and RMSE, sign, quality flags."""
    by_name = {log.name: log for log in logs}
    rows = []
    for name, pred in predictions.items():
        r, log = pred.result, by_name[name]
        rows.append(
            {
                "file": name,
                "distance [km]": r.distance_km,
                "measured [Wh]": r.measured_wh,
                "predicted [Wh]": r.predicted_wh,
                "error [%]": r.error_pct,
                "R² (per second)": r.r2,
                "quality": "; ".join(log.quality) or "ok",
                "RMSE [W]": r.rmse_w,
                "battery sign": short_sign(log.sign),
            }
        )
    return pd.DataFrame(rows)


def short_sign(sign: str) -> str:
    """A log's sign sentence without its explanation: "battery current is negative while discharging (detected)"."""
    head, _, rest = sign.partition(" (")
    how = "detected" if rest.startswith("detected") else "chosen" if rest.startswith("chosen") else ""
    return f"{head} ({how})" if how else head


def error_summary(table: pd.DataFrame) -> dict:
    """Median and p90 of |trip energy error| [%] and median R² of a trips table (NaN-free rows)."""
    err = np.abs(table["error [%]"].to_numpy(dtype=float))
    err = err[np.isfinite(err)]
    r2 = table["R² (per second)"].to_numpy(dtype=float)
    r2 = r2[np.isfinite(r2)]
    return {
        "median_abs_pct": float(np.median(err)) if err.size else math.nan,
        "p90_abs_pct": float(np.percentile(err, 90)) if err.size else math.nan,
        "median_r2": float(np.median(r2)) if r2.size else math.nan,
        "count": int(err.size),
    }


def _shown(name: str, value: float) -> float:
    return value * _SHOWN[name][2]


def params_table(report: LogsFitReport, preset: LogParams, autofit: LogParams | None) -> pd.DataFrame:
    """The fitted parameters with their bootstrap intervals, beside the EPA-based Auto-fit and the preset."""
    bounds = {h.name: h for h in report.fit.bounds}
    level = f"{100 * report.level:.0f} %"
    rows = []
    for name in LOG_PARAMETERS:
        label, unit, _factor = _SHOWN[name]
        low, high = report.intervals.get(name, (math.nan, math.nan))  # none from fewer than 3 trips
        hit = bounds.get(name)
        rows.append(
            {
                "parameter": f"{label} [{unit}]",
                "fit to the trips": _shown(name, report.fit.params.value(name)),
                f"{level} low": _shown(name, low),
                f"{level} high": _shown(name, high),
                "EPA Auto-fit": _shown(name, autofit.value(name)) if autofit is not None else math.nan,
                "preset": _shown(name, preset.value(name)),
                "bound": ""
                if hit is None
                else (f"{hit.kind} ({_shown(name, hit.limit):g})" if hit.kind in ("lower", "upper") else hit.kind),
            }
        )
    return pd.DataFrame(rows)


def loo_table(report: LogsFitReport) -> pd.DataFrame:
    """Leave-one-trip-out: each trip predicted by a fit to the others."""
    return pd.DataFrame(
        [
            {
                "file": t.name,
                "measured [Wh]": t.measured_wh,
                "predicted without it [Wh]": t.predicted_wh,
                "error [%]": t.error_pct,
                "R² (per second)": t.r2,
                "in the fit": t.used_in_fit,
            }
            for t in report.leave_one_out
        ]
    )


def loo_summary(report: LogsFitReport) -> dict:
    d = report.to_dict()["leave_one_out"]
    return {
        "median_abs_pct": d["median_abs_error_pct"],
        "p90_abs_pct": d["p90_abs_error_pct"],
        "median_r2": d["median_r2"],
        "count": len(report.leave_one_out),
    }


def excluded_table(report: LogsFitReport) -> pd.DataFrame:
    return pd.DataFrame(
        [{"file": name, "why": "; ".join(reasons)} for name, reasons in report.fit.trips_excluded.items()]
    )


def bound_lines(report: LogsFitReport) -> list[str]:
    """Sentences on the fit's bound hits (a parameter at a limit, or one the data cannot identify)."""
    out = []
    for hit in report.fit.bounds:
        label, unit, _ = _SHOWN[hit.name]
        label = label[:1].upper() + label[1:]
        value = f"{_shown(hit.name, hit.value):.4g} {unit}"
        if hit.kind in ("lower", "upper"):
            out.append(f"{label} is at its {hit.kind} limit ({value}): the trips ask for a value beyond it.")
        elif hit.kind == "unidentified":
            out.append(f"{label} cannot be told from these trips; it stays at {value}.")
        else:
            out.append(f"{label} is locked at {value}.")
    return out


# ---- figure inputs -------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TripView:
    """What the charts of one trip need: its points, the fitted line over them and its speed [km/h]."""

    points: dict
    lines: dict
    cold_lines: dict | None
    cold_w: float
    speed_kmh: np.ndarray


def trip_view(prediction: TripPrediction, log: TripLog, params: LogParams) -> TripView:
    points = operating_points(prediction)
    p = prediction.p_tractive_w
    p_min, p_max = float(np.min(p)), float(np.max(p))
    cold_w = mean_cold_w(log, params)
    lines = fitted_lines_kw(params, p_min, p_max)
    cold_lines = fitted_lines_kw(params, p_min, p_max, cold_w=cold_w) if cold_w > 1.0 else None
    return TripView(
        points=points,
        lines=lines,
        cold_lines=cold_lines,
        cold_w=cold_w,
        speed_kmh=np.asarray(prediction.speed_mps) / MPS_PER_KMH,
    )


#: The drive cycle whose tractive power spans the model preview's axis (US06, EPA's hardest: full power and braking).
PREVIEW_CYCLE = "us06"


def model_preview(vehicle) -> dict:
    """The preset's bi-directional Willans line over the tractive power the vehicle needs on US06 [kW], for the page
    before any trip is loaded: the line every second of a loaded trip is drawn against."""
    from willans_core import load_cycle

    p = services.run(vehicle, load_cycle(PREVIEW_CYCLE), vehicle.preset).traces["p_tractive_w"]
    return fitted_lines_kw(preset_params(vehicle), float(np.min(p)), float(np.max(p)))


def model_line_figure(vehicle):
    """The page's chart before any trip is loaded: ``model_preview`` drawn (figure, frame)."""
    from ui import logs_figures

    return logs_figures.willans_lines(
        model_preview(vehicle),
        f"The line each second of a trip is drawn against: {text.chart(vehicle.name)}, preset",
        "preset",
    )


#: How a figure names the parameters a trip is predicted with, by source.
PARAMS_LABELS = {"preset": "preset", "autofit": "EPA Auto-fit", "fit": "fit to the trips"}


def trip_figures(view: TripView, trip_name: str, vehicle_name: str, params_label: str) -> dict:
    """One trip's two charts (``logs_power``, ``logs_willans`` -> (figure, frame)): the page, the report and the
    render test draw these."""
    from ui import logs_figures

    shown = text.chart(trip_name)
    return {
        "logs_power": logs_figures.power_over_time(
            view, f"Battery power, measured and predicted ({params_label}): {shown} with {text.chart(vehicle_name)}"
        ),
        "logs_willans": logs_figures.willans_cloud(
            view, f"Each second on the bi-directional Willans line: {shown}", params_label
        ),
    }


def cold_figure(params: LogParams, logs: list[TripLog], vehicle_name: str):
    """The fitted cold term as a curve with each trip's mean (figure, frame)."""
    from ui import logs_figures

    curve, marks = cold_inputs(params, logs)
    return logs_figures.cold_curve(
        curve,
        marks,
        params.cold_reference_c,
        params.cold_w_per_k,
        f"Extra battery power of a cold battery, fitted: {text.chart(vehicle_name)}",
    )


def cold_inputs(params: LogParams, logs: list[TripLog]) -> tuple[dict, list[dict]]:
    """The cold curve and each trip's mean temperature with its mean cold term [kW]."""
    temps = [(log.name, trip_temperature_c(log)) for log in logs]
    known = [t for _n, t in temps if t is not None]
    low = min([-15.0, *[t - 3.0 for t in known]])
    high = max([35.0, *[t + 3.0 for t in known]])
    curve = cold_curve_kw(params, low, high)
    marks = [
        {"file": name, "label": text.chart(name), "temperature_c": t, "extra_kw": mean_cold_w(log, params) / 1000.0}
        for (name, t), log in zip(temps, logs, strict=True)
        if t is not None
    ]
    return curve, marks


def sign_choices() -> tuple[str, ...]:
    return SIGN_CHOICES


def mass_limits() -> tuple[float, float]:
    return EXTRA_MASS_LIMITS_KG


def interval_level() -> float:
    return INTERVAL_LEVEL


# ---- the report --------------------------------------------------------------------------------------------------


def fingerprint() -> str:
    """What the logs' report content depends on (empty when no trip is loaded)."""
    trips = files()
    if not trips:
        return ""
    return json.dumps(
        {"trips": _trip_keys(trips), "settings": settings(), "fit": state.log_fit_inputs()},
        sort_keys=True,
        default=str,
    )


def report_content() -> dict | None:
    """The logs' figures and tables for the HTML report and the figure ZIP, or None when no trip is loaded.

    What the logs page shows with its current settings: the trips table with the chosen parameters, the
    plotted trip's two charts, and (when the fit asked for is current) the fit's parameters, leave-one-out
    table, trips left out and the cold curve. Returns ``{"lines": [...], "tables": {...}, "figures": {...}}``.
    """
    trips = files()
    if not trips:
        return None
    opts = settings()
    sign, extra_mass = opts["sign"], float(opts["extra_mass_kg"])
    vkey = vehicle_key(opts["vehicle"])
    try:
        vehicle = vehicle_of(vkey)
    except (ParameterError, KeyError, ValueError):
        return None
    logs, errors = read_all(trips, sign)
    if not logs:
        return None
    report, _error, fit_state = current_fit(trips, errors, sign, vkey, extra_mass)
    autofit, autofit_note = autofit_params(vehicle)
    choices = {"preset": preset_params(vehicle), "autofit": autofit, "fit": report.fit.params if report else None}
    source = opts["source"] if choices.get(opts["source"]) is not None else "preset"
    params = choices[source]
    label = PARAMS_LABELS[source]
    predictions = predict_all(trips, errors, sign, vkey, extra_mass, params)
    table = trips_table(predictions, logs)
    summary = error_summary(table)
    lines = [
        f"{len(logs)} logged trip(s) of {vehicle.name} (+{extra_mass:.0f} kg), predicted with {SOURCES[source]}: "
        f"median |trip energy error| {summary['median_abs_pct']:.1f} %, p90 {summary['p90_abs_pct']:.1f} %, "
        f"median per-second R² {summary['median_r2']:.3f}."
    ]
    if errors:
        lines.append("Not loaded: " + "; ".join(f"{name}: {message}" for name, message in errors.items()))
    if has_samples():
        lines.append(SAMPLE_CITATION)
    tables = {"logs_trips": table}
    name = opts.get("trip")
    name = name if name in predictions else next(iter(predictions))
    by_name = {log.name: log for log in logs}
    figures = trip_figures(trip_view(predictions[name], by_name[name], params), name, vehicle.name, label)
    if report is not None and fit_state == "current":
        loo = loo_summary(report)
        lines.append(
            f"Fit to {len(report.fit.trips_used)} trip(s): leave-one-trip-out median |error| {loo['median_abs_pct']:.1f} %, "
            f"p90 {loo['p90_abs_pct']:.1f} %, median R² {loo['median_r2']:.3f}; {100 * report.level:.0f} % intervals "
            f"from {report.resamples} bootstrap resamples of whole trips. {autofit_note}."
        )
        lines.extend(bound_lines(report))
        tables["logs_params"] = params_table(report, preset_params(vehicle), autofit)
        tables["logs_loo"] = loo_table(report)
        excluded = excluded_table(report)
        if len(excluded):
            tables["logs_excluded"] = excluded
        figures["logs_cold"] = cold_figure(report.fit.params, logs, vehicle.name)
    return {"lines": lines, "tables": tables, "figures": figures}


def sample_figures() -> dict:
    """The logs page's figures: the vehicle's line before an upload, and the three of one shipped winter trip fitted on
    its own ("logs/..." -> (figure, frame)).

    For the figure-rendering test (``ui.report.page_figures``): the calls the page makes, without a session.
    Empty when the sample is not in this installation.
    """
    name = "TripB03.csv"
    try:
        data = (SAMPLE_DIR / "1hz" / name).read_bytes()
    except OSError:
        return {}
    log = read_log(data, name=name)
    vehicle = load_vehicle(DEFAULT_VEHICLE)
    params = fit_logs([log], vehicle, resamples=0).fit.params
    view = trip_view(predict_trip(log, vehicle, params), log, params)
    trip = trip_figures(view, name, vehicle.name, PARAMS_LABELS["fit"])
    return {
        "logs/model_line": model_line_figure(vehicle),
        "logs/power": trip["logs_power"],
        "logs/willans": trip["logs_willans"],
        "logs/cold": cold_figure(params, [log], vehicle.name),
    }
