"""Design what-ifs in the units people buy by: Δ label MPGe, Δ kWh/100 mi and Δ range.

A :class:`WhatIf` changes a vehicle (mass, road load A/B/C or a Cd·A change)
and its powertrain (any of the four tuned parameters, the regen cutoff and
limit, the accessory load, an extra heating or cooling load); the label
(:func:`~willans_core.label.vehicle_label`) is computed before and after, on
City, Highway and Combined. :func:`tornado` moves each input by ±10 % and
reports the change in range; :func:`accessory_curve` gives range against the
accessory load and the range lost per 100 W.

Assumptions (docs/METHOD.md, "Design what-ifs"):

- a mass change moves the test mass (inertia, Eq. 3.6) and, unless
  ``rolling_with_mass`` is False, scales A in proportion (A is mostly tyre
  rolling resistance, proportional to the normal load);
- a Cd·A change moves C by ``½·ρ·Δ(Cd·A)`` with ρ = :data:`AIR_DENSITY_KG_PER_M3`;
- an extra load is a constant battery load over the whole cycle (heating or
  cooling), exactly additive (∂P_bat/∂P_accy = 1, Eq. 4.3). It is a what-if,
  not a measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .errors import ParameterError
from .label import LabelResult, vehicle_label
from .powertrain import HARD_LIMITS, PowertrainParams
from .units import MPS_PER_MPH, N_PER_LBF
from .vehicles import VEHICLE_LIMITS, Vehicle

#: Density of dry air at 20 °C and 101.325 kPa [kg/m³]: p / (R_air·T) = 101,325 / (287.05 × 293.15).
AIR_DENSITY_KG_PER_M3 = 1.204
#: Allowed range of a road-load scale factor (a fraction of the vehicle's own A, B or C).
SCALE_LIMITS = (0.1, 3.0)
#: Allowed range of a Cd·A change [m²].
CDA_DELTA_LIMITS_M2 = (-2.0, 2.0)
#: Allowed range of an extra constant (heating or cooling) load [W].
EXTRA_LOAD_LIMITS_W = (0.0, 8000.0)
#: Allowed range of a mass change [kg] (the result must also stay within the vehicle's 300-10,000 kg).
MASS_DELTA_LIMITS_KG = (-2000.0, 5000.0)
#: Relative change of each input in the tornado chart.
TORNADO_FRACTION = 0.10
#: Inputs of the tornado chart: name -> (label, unit).
TORNADO_INPUTS = {
    "mass": ("test mass", "kg"),
    "a": ("road load A", "lbf"),
    "b": ("road load B", "lbf/mph"),
    "c": ("road load C", "lbf/mph²"),
    "marginal_efficiency": ("marginal efficiency", "fraction"),
    "offset_w": ("powertrain offset", "W"),
    "accessory_w": ("accessory load", "W"),
    "regen_fraction": ("regen fraction", "fraction"),
    "cutoff_mph": ("regen cutoff", "mph"),
}
_LABEL_PARTS = ("city", "highway", "combined")


@dataclass(frozen=True, kw_only=True)
class WhatIf:
    """Changes to a vehicle and its parameters; the defaults change nothing.

    Parameters
    ----------
    mass_delta_kg : float
        Added test mass [kg] (negative removes mass).
    scale_a, scale_b, scale_c : float
        Factors on the road-load coefficients A, B, C.
    cda_delta_m2 : float
        Change of drag area Cd·A [m²], applied to C after ``scale_c``.
    marginal_efficiency, offset_w, accessory_w, regen_fraction : float, optional
        New values of the tuned parameters (fractions, W).
    cutoff_mph, max_regen_kw : float, optional
        New regen cutoff [mph] and regen power limit [kW] (``inf`` for none).
    extra_load_w : float
        Extra constant heating or cooling load [W], on top of the accessory load.
    rolling_with_mass : bool
        Scale A with the mass (default True).
    """

    mass_delta_kg: float = 0.0
    scale_a: float = 1.0
    scale_b: float = 1.0
    scale_c: float = 1.0
    cda_delta_m2: float = 0.0
    marginal_efficiency: float | None = None
    offset_w: float | None = None
    accessory_w: float | None = None
    regen_fraction: float | None = None
    cutoff_mph: float | None = None
    max_regen_kw: float | None = None
    extra_load_w: float = 0.0
    rolling_with_mass: bool = field(default=True)

    def __post_init__(self):
        _check("mass_delta_kg", self.mass_delta_kg, MASS_DELTA_LIMITS_KG, "kg")
        for name in ("scale_a", "scale_b", "scale_c"):
            _check(name, getattr(self, name), SCALE_LIMITS, "(factor)")
        _check("cda_delta_m2", self.cda_delta_m2, CDA_DELTA_LIMITS_M2, "m²")
        _check("extra_load_w", self.extra_load_w, EXTRA_LOAD_LIMITS_W, "W")
        if self.max_regen_kw is not None and not (_number("max_regen_kw", self.max_regen_kw) > 0):
            raise ParameterError(f"max_regen_kw = {self.max_regen_kw!r} kW must be positive (inf for no limit)")
        for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction", "cutoff_mph"):
            value = getattr(self, name)
            if value is not None:
                _number(name, value)

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _number(name: str, value) -> float:
    if isinstance(value, bool):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if math.isnan(number):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    return number


def _check(name: str, value, limits: tuple[float, float], unit: str) -> None:
    number = _number(name, value)
    low, high = limits
    if not (low <= number <= high):
        raise ParameterError(f"{name} = {number:g} {unit} is out of range; allowed {low:g} to {high:g} {unit}")


def c_delta_lbf_per_mph2(cda_delta_m2: float) -> float:
    """Change of road-load C for a drag-area change: ``½·ρ·Δ(Cd·A)`` converted to lbf/mph²."""
    return 0.5 * AIR_DENSITY_KG_PER_M3 * cda_delta_m2 * MPS_PER_MPH**2 / N_PER_LBF


def apply_whatif(vehicle: Vehicle, params: PowertrainParams, whatif: WhatIf) -> tuple[Vehicle, PowertrainParams]:
    """The changed vehicle and parameters (the extra load is not in them; :func:`whatif_label` adds it).

    Raises
    ------
    ParameterError
        If a changed value leaves the vehicle's or the parameters' allowed range.
    """
    mass = vehicle.test_mass_kg + whatif.mass_delta_kg
    if not (300.0 <= mass <= 10_000.0):
        raise ParameterError(
            f"test mass {vehicle.test_mass_kg:.0f} kg {whatif.mass_delta_kg:+g} kg = {mass:.0f} kg is out of range; "
            "allowed 300 to 10,000 kg"
        )
    rolling = mass / vehicle.test_mass_kg if whatif.rolling_with_mass else 1.0
    changed_vehicle = replace(
        vehicle,
        test_mass_kg=mass,
        a_lbf=vehicle.a_lbf * rolling * whatif.scale_a,
        b_lbf_per_mph=vehicle.b_lbf_per_mph * whatif.scale_b,
        c_lbf_per_mph2=max(vehicle.c_lbf_per_mph2 * whatif.scale_c + c_delta_lbf_per_mph2(whatif.cda_delta_m2), 0.0),
    )
    changes = {}
    for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"):
        value = getattr(whatif, name)
        if value is not None:
            changes[name] = float(value)
    if whatif.cutoff_mph is not None:
        changes["cutoff_mps"] = float(whatif.cutoff_mph) * MPS_PER_MPH
    if whatif.max_regen_kw is not None:
        changes["max_regen_w"] = float(whatif.max_regen_kw) * 1000.0
    return changed_vehicle, replace(params, **changes)


@dataclass(frozen=True, kw_only=True)
class WhatIfResult:
    """Baseline and changed label of one vehicle. Deltas are changed minus baseline."""

    vehicle_id: str
    whatif: WhatIf
    baseline: LabelResult
    changed: LabelResult

    def deltas(self) -> dict:
        """Per part (``city``, ``highway``, ``combined``): Δ label MPGe, Δ kWh/100 mi, Δ range [mi] (None unknown)."""
        out = {}
        for part in _LABEL_PARTS:
            base, new = getattr(self.baseline, part), getattr(self.changed, part)
            out[part] = {
                "label_mpge": new.label_mpge - base.label_mpge,
                "label_kwh_per_100mi": new.label_kwh_per_100mi - base.label_kwh_per_100mi,
                "range_mi": None if base.range_mi is None else new.range_mi - base.range_mi,
                "range_pct": 100.0 * (base.adjusted_dc_wh_per_mi / new.adjusted_dc_wh_per_mi - 1.0),
            }
        return out

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "vehicle": self.vehicle_id,
            "whatif": self.whatif.to_dict(),
            "what_if_note": "a what-if on the model, not a measurement",
            "baseline": self.baseline.to_dict(),
            "changed": self.changed.to_dict(),
            "delta": self.deltas(),
        }


def whatif_label(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    whatif: WhatIf | None = None,
    *,
    usable_kwh: float | None = None,
    method: str = "auto",
) -> WhatIfResult:
    """Label before and after a what-if (parameters default to the vehicle's preset).

    ``usable_kwh`` defaults to the vehicle's own (thesis vehicles); without it ranges are None
    but ``range_pct`` (the relative change of range) is still given.
    """
    params = vehicle.preset if params is None else params
    whatif = WhatIf() if whatif is None else whatif
    if usable_kwh is None and math.isfinite(vehicle.usable_kwh):
        usable_kwh = vehicle.usable_kwh
    baseline = vehicle_label(vehicle, params, usable_kwh=usable_kwh, method=method)
    new_vehicle, new_params = apply_whatif(vehicle, params, whatif)
    changed = vehicle_label(
        new_vehicle, new_params, usable_kwh=usable_kwh, method=method, extra_load_w=whatif.extra_load_w
    )
    return WhatIfResult(vehicle_id=vehicle.vehicle_id, whatif=whatif, baseline=baseline, changed=changed)


def _tornado_whatif(vehicle: Vehicle, params: PowertrainParams, name: str, factor: float) -> tuple[WhatIf, float, bool]:
    """A what-if moving one input by ``factor`` (e.g. 1.1); returns it, the value used and whether it was clipped."""
    if name == "mass":  # clipped to the vehicle's allowed mass, as ME and RF are to theirs
        value = vehicle.test_mass_kg * factor
        clipped = min(max(value, VEHICLE_LIMITS["test_mass_kg"][0]), VEHICLE_LIMITS["test_mass_kg"][1])
        w = WhatIf(mass_delta_kg=clipped - vehicle.test_mass_kg, rolling_with_mass=False)
        return w, clipped, clipped != value
    if name in ("a", "b", "c"):
        field_name = {"a": "a_lbf", "b": "b_lbf_per_mph", "c": "c_lbf_per_mph2"}[name]
        base = getattr(vehicle, field_name)
        low, high = VEHICLE_LIMITS[field_name]
        value = base * factor
        clipped = min(max(value, low), high)
        scale = clipped / base if base else 1.0
        w = WhatIf(
            scale_a=scale if name == "a" else 1.0,
            scale_b=scale if name == "b" else 1.0,
            scale_c=scale if name == "c" else 1.0,
        )
        return w, clipped, clipped != value
    if name == "cutoff_mph":
        value = params.cutoff_mph * factor
        high = HARD_LIMITS["cutoff_mps"][1] / MPS_PER_MPH
        clipped = min(value, high)
        return WhatIf(cutoff_mph=clipped), clipped, clipped != value
    low, high = HARD_LIMITS[name]
    value = getattr(params, name) * factor
    clipped = min(max(value, low), high)
    change: dict[str, Any] = {name: clipped}  # one tuned parameter, named at run time
    return WhatIf(**change), clipped, clipped != value


@dataclass(frozen=True, kw_only=True)
class TornadoRow:
    """One input moved down and up by the tornado fraction; Δ are changed minus baseline, combined."""

    name: str
    label: str
    unit: str
    base_value: float
    low_value: float
    high_value: float
    clipped: bool
    delta_range_mi_low: float | None
    delta_range_mi_high: float | None
    delta_range_pct_low: float
    delta_range_pct_high: float
    delta_kwh_per_100mi_low: float
    delta_kwh_per_100mi_high: float

    @property
    def swing_pct(self) -> float:
        """``|Δ range high − Δ range low|`` [%], the bar length that orders the chart."""
        return abs(self.delta_range_pct_high - self.delta_range_pct_low)

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {f.name: getattr(self, f.name) for f in fields(self)} | {"swing_pct": self.swing_pct}


def tornado(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    *,
    usable_kwh: float | None = None,
    fraction: float = TORNADO_FRACTION,
) -> list[TornadoRow]:
    """Each input of :data:`TORNADO_INPUTS` at ``(1 ± fraction)`` × its value, the others held: Δ combined range.

    Mass here moves inertia only (A is its own bar). Inputs pushed past a hard limit (ME or RF above 1)
    are clipped to it (``clipped``). Rows are ordered by swing, largest first.
    """
    if not (0.0 < _number("fraction", fraction) <= 0.5):
        raise ParameterError(f"tornado fraction {fraction!r} is out of range; allowed above 0 up to 0.5")
    params = vehicle.preset if params is None else params
    rows = []
    for name, (label, unit) in TORNADO_INPUTS.items():
        ends = {}
        for side, factor in (("low", 1.0 - fraction), ("high", 1.0 + fraction)):
            w, value, clipped = _tornado_whatif(vehicle, params, name, factor)
            result = whatif_label(vehicle, params, w, usable_kwh=usable_kwh)
            ends[side] = (value, clipped, result.deltas()["combined"])
        base_value = {
            "mass": vehicle.test_mass_kg,
            "a": vehicle.a_lbf,
            "b": vehicle.b_lbf_per_mph,
            "c": vehicle.c_lbf_per_mph2,
            "cutoff_mph": params.cutoff_mph,
        }.get(name)
        if base_value is None:
            base_value = getattr(params, name)
        rows.append(
            TornadoRow(
                name=name,
                label=label,
                unit=unit,
                base_value=float(base_value),
                low_value=float(ends["low"][0]),
                high_value=float(ends["high"][0]),
                clipped=ends["low"][1] or ends["high"][1],
                delta_range_mi_low=ends["low"][2]["range_mi"],
                delta_range_mi_high=ends["high"][2]["range_mi"],
                delta_range_pct_low=ends["low"][2]["range_pct"],
                delta_range_pct_high=ends["high"][2]["range_pct"],
                delta_kwh_per_100mi_low=ends["low"][2]["label_kwh_per_100mi"],
                delta_kwh_per_100mi_high=ends["high"][2]["label_kwh_per_100mi"],
            )
        )
    rows.sort(key=lambda r: r.swing_pct, reverse=True)
    return rows


@dataclass(frozen=True, kw_only=True, eq=False)
class AccessoryCurve:
    """Label range against accessory load; arrays along the load axis.

    ``range_mi`` maps ``city``/``highway``/``combined`` to arrays (None when the usable energy is
    unknown); ``range_pct`` is the range relative to the current accessory load's [%]. ``per_100w_mi``
    (and ``per_100w_pct``) is the range change of +100 W at the current load.
    """

    accessory_w: np.ndarray
    current_accessory_w: float
    range_mi: dict | None
    range_pct: dict
    per_100w_mi: dict | None
    per_100w_pct: dict

    def __post_init__(self):
        for arr in [self.accessory_w, *self.range_pct.values(), *(self.range_mi or {}).values()]:
            arr.setflags(write=False)

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "accessory_w": self.accessory_w.tolist(),
            "current_accessory_w": self.current_accessory_w,
            "range_mi": None if self.range_mi is None else {k: v.tolist() for k, v in self.range_mi.items()},
            "range_pct": {k: v.tolist() for k, v in self.range_pct.items()},
            "per_100w_mi": self.per_100w_mi,
            "per_100w_pct": self.per_100w_pct,
        }


#: Top of the default accessory-load curve [W]: the loads a summer-to-mild-winter cabin draws. (The hard limit
#: is higher, 10 kW, so that logged winter heaters fit; the curve's 100 W steps stay readable at 3 kW.)
ACCESSORY_CURVE_MAX_W = 3000.0


def accessory_curve(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    *,
    usable_kwh: float | None = None,
    loads_w=None,
) -> AccessoryCurve:
    """Range against accessory load (0-3000 W by default) and the range per 100 W at the current load.

    Battery energy is linear in the accessory load (Eq. 4.3, ∂P/∂P_accy = 1), so each point is the
    baseline plus a constant load; range is ``usable / E`` and falls hyperbolically.
    """
    params = vehicle.preset if params is None else params
    if usable_kwh is None and math.isfinite(vehicle.usable_kwh):
        usable_kwh = vehicle.usable_kwh
    loads = np.linspace(0.0, ACCESSORY_CURVE_MAX_W, 31) if loads_w is None else np.asarray(loads_w, float)
    if loads.ndim != 1 or loads.size == 0 or not np.all(np.isfinite(loads)) or np.any(loads < 0):
        raise ParameterError("accessory loads must be a non-empty list of finite, non-negative watts")
    current = params.accessory_w
    base = vehicle_label(vehicle, params, usable_kwh=usable_kwh)
    labels = [vehicle_label(vehicle, params, usable_kwh=usable_kwh, extra_load_w=p - current) for p in loads]
    plus = vehicle_label(vehicle, params, usable_kwh=usable_kwh, extra_load_w=100.0)
    range_pct, range_mi, per_mi, per_pct = {}, {}, {}, {}
    for part in _LABEL_PARTS:
        e0 = getattr(base, part).adjusted_dc_wh_per_mi
        energies = np.array([getattr(lab, part).adjusted_dc_wh_per_mi for lab in labels])
        range_pct[part] = 100.0 * (e0 / energies - 1.0)
        per_pct[part] = 100.0 * (e0 / getattr(plus, part).adjusted_dc_wh_per_mi - 1.0)
        if usable_kwh is not None:
            range_mi[part] = np.array([getattr(lab, part).range_mi for lab in labels])
            per_mi[part] = getattr(plus, part).range_mi - getattr(base, part).range_mi
    return AccessoryCurve(
        accessory_w=loads,
        current_accessory_w=current,
        range_mi=range_mi if usable_kwh is not None else None,
        range_pct=range_pct,
        per_100w_mi=per_mi if usable_kwh is not None else None,
        per_100w_pct=per_pct,
    )


def whatif_from_changes(
    params: PowertrainParams,
    *,
    mass_delta_kg: float = 0.0,
    scale_a: float = 1.0,
    scale_b: float = 1.0,
    scale_c: float = 1.0,
    cda_delta_m2: float = 0.0,
    marginal_efficiency_delta: float = 0.0,
    offset_delta_w: float = 0.0,
    accessory_delta_w: float = 0.0,
    regen_fraction_delta: float = 0.0,
    cutoff_delta_mph: float = 0.0,
    max_regen_kw: float | None = None,
    extra_load_w: float = 0.0,
    rolling_with_mass: bool = True,
) -> WhatIf:
    """A :class:`WhatIf` from changes relative to ``params`` (what the dashboard's controls give).

    Parameter changes are added to the current values (ME and RF as fractions: +0.01 is one
    percentage point); a zero change leaves the parameter as it is. ``max_regen_kw`` None keeps
    the current limit.
    """
    new = {}
    for name, delta in (
        ("marginal_efficiency", marginal_efficiency_delta),
        ("offset_w", offset_delta_w),
        ("accessory_w", accessory_delta_w),
        ("regen_fraction", regen_fraction_delta),
    ):
        if _number(name, delta) != 0.0:
            new[name] = getattr(params, name) + float(delta)
    if _number("cutoff_mph", cutoff_delta_mph) != 0.0:
        new["cutoff_mph"] = params.cutoff_mph + float(cutoff_delta_mph)
    return WhatIf(
        mass_delta_kg=mass_delta_kg,
        scale_a=scale_a,
        scale_b=scale_b,
        scale_c=scale_c,
        cda_delta_m2=cda_delta_m2,
        max_regen_kw=max_regen_kw,
        extra_load_w=extra_load_w,
        rolling_with_mass=bool(rolling_with_mass),
        **new,
    )
