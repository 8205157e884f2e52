"""What the real-world-logs page draws, as numbers: per-second operating points, the fitted line, the cold curve.

Pure numpy, no fitting: the parameters come from :mod:`willans_core.logfit`.

Per step of a logged trip (docs/METHOD.md, "Logged drives") the model's battery
power less the measured HVAC power is

    P_bat − P_HVAC = P⁺_TR/ME + ME·RF·P⁻_TR + offset·[moving] + P_accy + k_cold·max(T_ref − T, 0)

so the per-second cloud ``(P_TR, P_bat − P_HVAC)`` of a trip lies about the
bi-directional Willans line of Eq. (3.12)-(3.16) (slope 1/ME above zero, ME·RF
below), lifted by the cold term where the battery is colder than ``T_ref``.
"""

from __future__ import annotations

import numpy as np

from .logfit import LogParams, TripPrediction, cold_kelvin
from .logs import TripLog
from .powertrain import willans_lines_kw

#: Phase of a step in :func:`operating_points`: standing, propelling (P_TR ≥ 0) or braking (P_TR < 0).
PHASES = ("idle", "propel", "brake")


def operating_points(prediction: TripPrediction) -> dict:
    """Per-step operating points of a predicted trip for the (P_TR, P_bat − P_HVAC) cloud.

    Parameters
    ----------
    prediction : TripPrediction
        From :func:`willans_core.logfit.predict_trip`.

    Returns
    -------
    dict
        ``time_s``, ``tractive_kw``, ``battery_less_hvac_kw`` (measured P_bat − P_HVAC),
        ``predicted_less_hvac_kw`` (the model's), ``hvac_kw`` [kW], one value per step, and
        ``phase`` (index into :data:`PHASES`: 0 standing, 1 propelling, 2 braking).
    """
    p_tr = np.asarray(prediction.p_tractive_w, dtype=float)
    moving = np.asarray(prediction.speed_mps, dtype=float) > 0.0
    phase = np.where(~moving, 0, np.where(p_tr >= 0.0, 1, 2))
    hvac = np.asarray(prediction.hvac_w, dtype=float)
    return {
        "time_s": np.asarray(prediction.time_s, dtype=float),
        "tractive_kw": p_tr / 1000.0,
        "battery_less_hvac_kw": (np.asarray(prediction.p_measured_w, dtype=float) - hvac) / 1000.0,
        "predicted_less_hvac_kw": (np.asarray(prediction.p_predicted_w, dtype=float) - hvac) / 1000.0,
        "hvac_kw": hvac / 1000.0,
        "phase": phase.astype(int),
    }


def mean_cold_w(log: TripLog, params: LogParams) -> float:
    """The cold term averaged over a trip's steps, ``k_cold · mean(max(T_ref − T, 0))`` [W] (0 without a temperature)."""
    kelvin = cold_kelvin(log, params.cold_reference_c)
    return float(params.cold_w_per_k * kelvin.mean()) if kelvin.size else 0.0


def fitted_lines_kw(
    params: LogParams, p_min_w: float, p_max_w: float, *, cold_w: float = 0.0, points: int = 60
) -> dict:
    """The bi-directional Willans line of logged-drive parameters, for drawing over the per-second cloud [kW].

    Propel, ``P_TR`` from 0 to ``p_max_w``: ``P_TR/ME + offset + P_accy + cold_w``; brake, ``P_TR``
    from ``p_min_w`` to 0: ``max(RF·P_TR, −P_max)·ME + offset + P_accy + cold_w``
    (:func:`willans_core.powertrain.willans_lines_kw`, Eq. 3.12-3.16, lifted by ``cold_w`` [W]).
    """
    lines = willans_lines_kw(params.powertrain, p_min_w, p_max_w, points)
    lift = float(cold_w) / 1000.0
    return {**lines, "propel_y_kw": lines["propel_y_kw"] + lift, "brake_y_kw": lines["brake_y_kw"] + lift}


def cold_curve_kw(params: LogParams, t_min_c: float = -15.0, t_max_c: float = 35.0, points: int = 101) -> dict:
    """The cold term's extra battery power against battery temperature [kW].

    ``k_cold · max(T_ref − T, 0)`` for ``T`` from ``t_min_c`` to ``t_max_c`` [°C]: zero above the
    reference temperature, rising by ``k_cold`` watts per kelvin below it.

    Returns
    -------
    dict
        ``temperature_c`` and ``extra_kw`` arrays.
    """
    temps = np.linspace(float(t_min_c), float(t_max_c), points)
    extra = params.cold_w_per_k * np.maximum(params.cold_reference_c - temps, 0.0) / 1000.0
    return {"temperature_c": temps, "extra_kw": extra}


def trip_temperature_c(log: TripLog) -> float | None:
    """A trip's mean temperature as the cold model reads it (battery, else ambient) [°C], or None without one."""
    temp = log.temperature_c
    if temp is None:
        return None
    finite = np.asarray(temp, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if finite.size else None
