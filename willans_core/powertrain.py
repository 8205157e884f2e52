"""The bi-directional Willans line powertrain, Eq. (3.10)-(3.20).

One marginal efficiency ME serves both directions (propel slope 1/ME, brake
slope ME), a constant offset applies in every moving step, an accessory load
is always on, and regen braking captures a fraction RF of the braking tractive
power above a low-speed cutoff, never beyond a maximum regen power. Battery
power is positive when discharging.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .errors import ParameterError
from .params import HARD_LIMITS, PLAUSIBLE_RANGES, REGISTRY, SWEEP_RANGES, TUNED_PARAMETERS, to_public
from .units import MPS_PER_MPH

#: Regen low-speed cutoff used by the thesis for every vehicle [mph] (Table 4.6).
DEFAULT_CUTOFF_MPH = 5.0


@dataclass(frozen=True, kw_only=True)
class PowertrainParams:
    """Powertrain inputs of the bi-directional Willans line.

    Parameters
    ----------
    marginal_efficiency : float
        ME, a fraction in [0.60, 1.00]; propel slope 1/ME, brake slope ME.
    offset_w : float
        Constant powertrain loss in every moving step [W].
    accessory_w : float
        Always-on accessory load [W].
    regen_fraction : float
        RF, share of braking tractive power routed to the motor, in [0, 1].
    cutoff_mps : float
        No regen at or below this step speed [m/s] (5 mph by default).
    max_regen_w : float
        Largest regen power at the wheel [W] (positive; ``inf`` for no limit).
    """

    marginal_efficiency: float
    offset_w: float
    accessory_w: float
    regen_fraction: float
    cutoff_mps: float = DEFAULT_CUTOFF_MPH * MPS_PER_MPH
    max_regen_w: float = math.inf

    def __post_init__(self):
        for spec in REGISTRY:
            name, (low, high) = spec.name, spec.hard
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ParameterError(f"{name} must be a number, got {value!r}")
            value = float(value)
            if math.isnan(value) or not (low <= value <= high):
                raise ParameterError(f"{name} = {value:g} (SI) is out of range; allowed {low:g} to {high:g}")
            if not spec.none_is_inf and math.isinf(value):
                raise ParameterError(f"{name} must be finite, got {value!r}")
            object.__setattr__(self, name, value + 0.0)  # + 0.0 turns -0.0 into 0.0: nothing shows "-0"

    @property
    def cutoff_mph(self) -> float:
        """Regen cutoff [mph]."""
        return self.cutoff_mps / MPS_PER_MPH

    def as_dict(self) -> dict:
        """Return the parameters as a plain dict (SI names)."""
        return {name: getattr(self, name) for name in _FIELDS}

    def to_dict(self) -> dict:
        """The parameters under their public names and units (fractions, W, mph, kW; None for no limit)."""
        return to_public(self.as_dict())


_FIELDS = tuple(f.name for f in fields(PowertrainParams))
if set(_FIELDS) != {p.name for p in REGISTRY}:  # pragma: no cover - a registry entry without a field, or back
    raise ImportError("PowertrainParams fields and the parameter registry (params.py) disagree")

__all__ = [
    "DEFAULT_CUTOFF_MPH",
    "HARD_LIMITS",
    "PLAUSIBLE_RANGES",
    "SWEEP_RANGES",
    "TUNED_PARAMETERS",
    "PowertrainParams",
    "battery_power_w",
    "willans_lines_kw",
]


def battery_power_w(
    p_tractive_w: np.ndarray,
    step_speed_mps: np.ndarray,
    moving: np.ndarray,
    *,
    marginal_efficiency,
    offset_w,
    accessory_w,
    regen_fraction,
    cutoff_mps,
    max_regen_w,
):
    """Battery and regen power per step, Eq. (3.12)-(3.17).

    Parameters
    ----------
    p_tractive_w : ndarray, shape S + (N,)
        Tractive power [W] per step (negative when braking).
    step_speed_mps, moving : ndarray, shape (N,)
        Step speed [m/s] and whether the vehicle moves in the step.
    marginal_efficiency, offset_w, accessory_w, regen_fraction, cutoff_mps, max_regen_w : float or ndarray
        Powertrain inputs; arrays of shape ``S`` broadcast against the leading
        axes of ``p_tractive_w`` (a batch of parameter sets is axis 0).

    Returns
    -------
    p_battery_w, p_regen_w : ndarray, shape S + (N,)
        Battery power [W], positive when discharging; regen power at the
        wheel routed to the motor [W], zero or negative.
    """
    me = np.asarray(marginal_efficiency, dtype=float)[..., None]
    off = np.asarray(offset_w, dtype=float)[..., None]
    acc = np.asarray(accessory_w, dtype=float)[..., None]
    rf = np.asarray(regen_fraction, dtype=float)[..., None]
    cutoff = np.asarray(cutoff_mps, dtype=float)[..., None]
    pmax = np.asarray(max_regen_w, dtype=float)[..., None]
    brake = moving & (p_tractive_w < 0.0)
    regen_on = brake & (step_speed_mps > cutoff)
    p_regen = np.where(regen_on, np.maximum(rf * p_tractive_w, -pmax), 0.0)
    p_motor = np.where(brake, p_regen * me, p_tractive_w / me) + off
    p_battery = np.where(moving, p_motor, 0.0) + acc
    return p_battery, p_regen


def willans_lines_kw(params: PowertrainParams, p_min_w: float, p_max_w: float, points: int = 60) -> dict:
    """Battery power along the propel and brake Willans lines, for plotting [kW].

    Propel, ``P_TR`` from 0 to ``p_max_w``: ``P_bat = P_TR/ME + offset + P_accy``
    (Eq. 3.12-3.13). Brake, ``P_TR`` from ``p_min_w`` (negative) to 0, regen
    active: ``P_bat = max(RF·P_TR, -P_max)·ME + offset + P_accy`` (Eq. 3.14-3.16).
    """
    me, base = params.marginal_efficiency, params.offset_w + params.accessory_w
    x_p = np.linspace(0.0, max(p_max_w, 1.0), points)
    x_b = np.linspace(min(p_min_w, -1.0), 0.0, points)
    y_b = np.maximum(params.regen_fraction * x_b, -params.max_regen_w) * me + base
    return {
        "propel_x_kw": x_p / 1000.0,
        "propel_y_kw": (x_p / me + base) / 1000.0,
        "brake_x_kw": x_b / 1000.0,
        "brake_y_kw": y_b / 1000.0,
    }
