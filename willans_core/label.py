"""From dynamometer results to the window sticker: label MPGe, kWh/100 mi and range.

EPA's label ("adjusted") values come from the unadjusted City (UDDS) and
Highway (HWFET) results (docs/METHOD.md "Label values and range"):

- the derived 5-cycle formula ``label = 1 / (a + b / unadjusted)`` (FE in
  MPG or MPGe; the 2017+ coefficients :data:`DERIVED_5CYCLE`), but the
  adjustment may not exceed 30 % (:data:`MAX_ADJUSTMENT`), so the label is
  never below ``0.7 × unadjusted``. For almost every BEV the cap binds
  ("0.7 cap"); below about 65.6 MPGe City or 42 MPGe Highway the derived
  formula gives more and is used ("derived 5-cycle").
- Combined weights City 55 % and Highway 45 % on energy per mile (a harmonic
  mean on MPGe).
- Label kWh/100 mi is wall-plug (AC) energy: adjusted DC energy over the
  charging efficiency.
- Range is the usable battery energy over the adjusted DC energy per mile,
  combined 55/45.

Sources: the coefficients as shipped in FASTSim's ``resources/longparams.json``
(with ``max_epa_adj = 0.3``); 40 CFR 600.210-12 (the derived 5-cycle formula),
40 CFR 600.116-12 and SAE J1634 (BEV range). A maker may run the full 5-cycle
tests and earn a smaller adjustment (many Teslas sit at 0.73-0.80 of the
unadjusted value); that needs tests the public data do not hold, so it is not
modelled here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cycles import load_cycle
from .errors import ParameterError
from .powertrain import PowertrainParams
from .simulation import simulate
from .units import WH_PER_GALLON_EQUIVALENT
from .vehicles import Vehicle

#: Derived 5-cycle coefficients for 2017+ labels, ``label = 1 / (a + b / FE)``: cycle -> (a [gal/mi], b [-]).
#: docs/METHOD.md "Label values and range"; FASTSim ``resources/longparams.json``; 40 CFR 600.210-12.
DERIVED_5CYCLE = {"city": (0.004091, 1.1601), "highway": (0.003191, 1.2945)}
#: The 2008-2016 set of the same formula (for reference; docs/METHOD.md "Label values and range").
DERIVED_5CYCLE_2008 = {"city": (0.003259, 1.1805), "highway": (0.001376, 1.3466)}
#: Largest allowed downward adjustment (FASTSim ``max_epa_adj``): the label is at least 70 % of the unadjusted value.
MAX_ADJUSTMENT = 0.3
#: The label factor when the cap binds.
CAP_FACTOR = 1.0 - MAX_ADJUSTMENT
#: Share of City in combined values, on energy per mile (Highway is the rest).
CITY_WEIGHT = 0.55
#: Label cycles and the drive cycles they come from.
LABEL_CYCLES = {"city": "udds", "highway": "hwfet"}

METHOD_CAP = "0.7 cap"
METHOD_DERIVED = "derived 5-cycle"
#: Allowed ``method`` arguments: ``auto`` applies EPA's rule (the larger of the two).
METHODS = ("auto", METHOD_CAP, METHOD_DERIVED)


def derived_5cycle_mpge(unadjusted_mpge, cycle: str):
    """Label fuel economy by the derived 5-cycle formula, uncapped: ``1 / (a + b / FE)``.

    Parameters
    ----------
    unadjusted_mpge : float or ndarray
        Unadjusted (dynamometer) fuel economy [MPGe], positive.
    cycle : {"city", "highway"}
        Which of EPA's two formulas (their coefficients ``a`` and ``b`` differ).

    Returns
    -------
    float or ndarray
        The label value [MPGe], the shape of ``unadjusted_mpge``.
    """
    a, b = _coefficients(cycle)
    u = _positive(unadjusted_mpge, "unadjusted MPGe")
    return 1.0 / (a + b / u)


def adjusted_mpge(unadjusted_mpge, cycle: str, method: str = "auto"):
    """Label (adjusted) fuel economy [MPGe] and the method used.

    ``auto`` is EPA's rule: the derived 5-cycle value, but never below
    ``0.7 × unadjusted`` (the adjustment may not exceed 30 %). ``"0.7 cap"``
    or ``"derived 5-cycle"`` force one formula.

    Returns
    -------
    label_mpge : float or ndarray
    method : str or ndarray of str
        ``"0.7 cap"`` or ``"derived 5-cycle"``, per element.
    """
    _check_method(method)
    u = _positive(unadjusted_mpge, "unadjusted MPGe")
    derived = derived_5cycle_mpge(u, cycle)
    capped = CAP_FACTOR * u
    if method == METHOD_CAP:
        label, used = capped, np.full(np.shape(u), METHOD_CAP)
    elif method == METHOD_DERIVED:
        label, used = derived, np.full(np.shape(u), METHOD_DERIVED)
    else:
        cap_binds = capped >= derived
        label = np.where(cap_binds, capped, derived)
        used = np.where(cap_binds, METHOD_CAP, METHOD_DERIVED)
    if np.ndim(label) == 0:
        return float(label), str(used)
    return label, used


def combined_wh_per_mi(city_wh_per_mi, highway_wh_per_mi):
    """Combined energy per mile, 55 % City and 45 % Highway on energy per mile [Wh/mi]."""
    return CITY_WEIGHT * np.asarray(city_wh_per_mi, dtype=float) + (1.0 - CITY_WEIGHT) * np.asarray(
        highway_wh_per_mi, dtype=float
    )


def combined_mpge(city_mpge, highway_mpge):
    """Combined fuel economy: the 55/45 harmonic mean, ``1 / (0.55/City + 0.45/Highway)`` [MPGe]."""
    c = _positive(city_mpge, "City MPGe")
    h = _positive(highway_mpge, "Highway MPGe")
    return 1.0 / (CITY_WEIGHT / c + (1.0 - CITY_WEIGHT) / h)


def kwh_per_100mi_from_mpge(mpge):
    """Wall-plug energy per 100 miles from MPGe: ``33.7 kWh/gal × 100 / MPGe`` [kWh/100 mi], Eq. (3.21)."""
    return WH_PER_GALLON_EQUIVALENT / 10.0 / _positive(mpge, "MPGe")


def range_mi(usable_kwh, adjusted_dc_wh_per_mi):
    """Range [mi]: usable battery energy [kWh] over adjusted DC energy per mile [Wh/mi]."""
    return _positive(usable_kwh, "usable energy") * 1000.0 / _positive(adjusted_dc_wh_per_mi, "DC energy per mile")


@dataclass(frozen=True, kw_only=True)
class CycleLabel:
    """Label values of one cycle (City, Highway) or of the 55/45 combination.

    ``dc_wh_per_mi`` is the unadjusted DC battery energy per mile;
    ``adjusted_dc_wh_per_mi`` the same after the label adjustment;
    ``label_kwh_per_100mi`` is wall-plug (AC). ``range_mi`` is None when the
    usable battery energy is unknown.
    """

    unadjusted_mpge: float
    label_mpge: float
    label_kwh_per_100mi: float
    dc_wh_per_mi: float
    adjusted_dc_wh_per_mi: float
    label_factor: float
    method: str
    range_mi: float | None

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "unadjusted_mpge": self.unadjusted_mpge,
            "label_mpge": self.label_mpge,
            "label_mpge_rounded": round(self.label_mpge),
            "label_kwh_per_100mi": self.label_kwh_per_100mi,
            "dc_wh_per_mi": self.dc_wh_per_mi,
            "adjusted_dc_wh_per_mi": self.adjusted_dc_wh_per_mi,
            "label_factor": self.label_factor,
            "method": self.method,
            "range_mi": self.range_mi,
        }


@dataclass(frozen=True, kw_only=True)
class LabelResult:
    """City, Highway and Combined label values, the range and the method used.

    ``method`` is ``"0.7 cap"`` or ``"derived 5-cycle"`` when both cycles
    used the same formula, else e.g. ``"derived 5-cycle (City), 0.7 cap (Highway)"``.
    ``range_mi`` (combined) is None when ``usable_kwh`` is None.
    """

    city: CycleLabel
    highway: CycleLabel
    combined: CycleLabel
    charge_efficiency: float
    usable_kwh: float | None
    method: str

    @property
    def range_mi(self) -> float | None:
        """Label range, combined 55/45 [mi]; None when the usable energy is unknown."""
        return self.combined.range_mi

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "city": self.city.to_dict(),
            "highway": self.highway.to_dict(),
            "combined": self.combined.to_dict(),
            "range_mi": self.range_mi,
            "range_mi_rounded": None if self.range_mi is None else round(self.range_mi),
            "usable_kwh": self.usable_kwh,
            "charge_efficiency": self.charge_efficiency,
            "method": self.method,
        }


def label_from_dc(
    city_dc_wh_per_mi: float,
    highway_dc_wh_per_mi: float,
    *,
    charge_efficiency: float,
    usable_kwh: float | None = None,
    method: str = "auto",
) -> LabelResult:
    """Label values from unadjusted DC battery energy per mile on City and Highway.

    Parameters
    ----------
    city_dc_wh_per_mi, highway_dc_wh_per_mi : float
        Unadjusted DC battery energy per mile [Wh/mi] on UDDS and HWFET.
    charge_efficiency : float
        Usable over AC recharge energy, a fraction (Eq. 3.23); turns DC into
        wall-plug energy (and DC into MPGe, Eq. 3.21-3.22).
    usable_kwh : float, optional
        Usable battery energy [kWh]; without it every range is None.
    method : {"auto", "0.7 cap", "derived 5-cycle"}
        ``"auto"`` is EPA's rule (the derived 5-cycle value, never below 0.7 × unadjusted);
        the others force one formula (see :func:`adjusted_mpge`).

    Returns
    -------
    LabelResult
        City, Highway and combined (55/45 on energy per mile) label values, the method used,
        the charging efficiency and the range.
    """
    eta = _fraction(charge_efficiency)
    if usable_kwh is not None:
        usable_kwh = float(_positive(usable_kwh, "usable energy"))
    cycles = {}
    for key, dc in (("city", city_dc_wh_per_mi), ("highway", highway_dc_wh_per_mi)):
        dc = float(_positive(dc, f"{key} DC energy per mile"))
        unadjusted = WH_PER_GALLON_EQUIVALENT * eta / dc
        label, used = adjusted_mpge(unadjusted, key, method)
        factor = label / unadjusted
        adjusted_dc = dc / factor
        cycles[key] = CycleLabel(
            unadjusted_mpge=unadjusted,
            label_mpge=label,
            label_kwh_per_100mi=adjusted_dc / eta / 10.0,
            dc_wh_per_mi=dc,
            adjusted_dc_wh_per_mi=adjusted_dc,
            label_factor=factor,
            method=used,
            range_mi=None if usable_kwh is None else float(range_mi(usable_kwh, adjusted_dc)),
        )
    city, highway = cycles["city"], cycles["highway"]
    dc_comb = float(combined_wh_per_mi(city.dc_wh_per_mi, highway.dc_wh_per_mi))
    adj_comb = float(combined_wh_per_mi(city.adjusted_dc_wh_per_mi, highway.adjusted_dc_wh_per_mi))
    if city.method == highway.method:
        used = city.method
    else:
        used = f"{city.method} (City), {highway.method} (Highway)"
    combined = CycleLabel(
        unadjusted_mpge=WH_PER_GALLON_EQUIVALENT * eta / dc_comb,
        label_mpge=WH_PER_GALLON_EQUIVALENT * eta / adj_comb,
        label_kwh_per_100mi=adj_comb / eta / 10.0,
        dc_wh_per_mi=dc_comb,
        adjusted_dc_wh_per_mi=adj_comb,
        label_factor=dc_comb / adj_comb,
        method=used,
        range_mi=None if usable_kwh is None else float(range_mi(usable_kwh, adj_comb)),
    )
    return LabelResult(
        city=city, highway=highway, combined=combined, charge_efficiency=eta, usable_kwh=usable_kwh, method=used
    )


def label_from_unadjusted(
    city_mpge: float,
    highway_mpge: float,
    *,
    charge_efficiency: float,
    usable_kwh: float | None = None,
    method: str = "auto",
) -> LabelResult:
    """Label values from unadjusted City and Highway MPGe (as the Test Car List prints them).

    The charging efficiency only matters for the DC values and the range;
    label MPGe and kWh/100 mi follow from the MPGe alone.
    """
    eta = _fraction(charge_efficiency)
    c = float(_positive(city_mpge, "City MPGe"))
    h = float(_positive(highway_mpge, "Highway MPGe"))
    return label_from_dc(
        WH_PER_GALLON_EQUIVALENT * eta / c,
        WH_PER_GALLON_EQUIVALENT * eta / h,
        charge_efficiency=eta,
        usable_kwh=usable_kwh,
        method=method,
    )


def model_dc_wh_per_mi(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    *,
    grade_pct: float = 0.0,
    extra_load_w: float = 0.0,
) -> dict[str, float]:
    """The model's net DC battery energy per mile on City (UDDS) and Highway (HWFET) [Wh/mi].

    ``extra_load_w`` is a constant load on top of the accessory load (a
    heating or cooling what-if) [W]; battery energy is linear in a constant
    load (∂P_bat/∂P_accy = 1, Eq. 4.3), so it adds ``P·t_cyc / d_cyc``.
    """
    params = vehicle.preset if params is None else params
    out = {}
    for key, cycle_id in LABEL_CYCLES.items():
        cycle = load_cycle(cycle_id)
        wh = float(simulate(vehicle, cycle, params, grade_pct=grade_pct).energies.battery_net_wh_per_mi)
        out[key] = wh + constant_load_wh_per_mi(extra_load_w, cycle.duration_s, cycle.distance_mi)
    return out


def constant_load_wh_per_mi(load_w: float, duration_s: float, distance_mi: float) -> float:
    """Energy per mile of a constant load over a cycle: ``P·t_cyc / 3600 / d_cyc`` [Wh/mi]."""
    load = float(load_w)
    if not math.isfinite(load):
        raise ParameterError(f"a constant load must be a finite number of watts, got {load_w!r}")
    return load * duration_s / 3600.0 / distance_mi


def vehicle_label(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    *,
    usable_kwh: float | None = None,
    method: str = "auto",
    grade_pct: float = 0.0,
    extra_load_w: float = 0.0,
) -> LabelResult:
    """The label the model gives a vehicle: simulate City and Highway, then adjust.

    Parameters default to the vehicle's preset; ``usable_kwh`` to the
    vehicle's own usable energy (the thesis vehicles), None where unknown.
    """
    if usable_kwh is None and math.isfinite(vehicle.usable_kwh):
        usable_kwh = vehicle.usable_kwh
    dc = model_dc_wh_per_mi(vehicle, params, grade_pct=grade_pct, extra_load_w=extra_load_w)
    return label_from_dc(
        dc["city"], dc["highway"], charge_efficiency=vehicle.charge_efficiency, usable_kwh=usable_kwh, method=method
    )


def _coefficients(cycle: str) -> tuple[float, float]:
    if cycle not in DERIVED_5CYCLE:
        raise ParameterError(f"label cycle {cycle!r} is not allowed; choose one of {', '.join(DERIVED_5CYCLE)}")
    return DERIVED_5CYCLE[cycle]


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ParameterError(f"label method {method!r} is not allowed; choose one of {', '.join(METHODS)}")


def _positive(value, what: str):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{what} must be a number, got {value!r}") from None
    if not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise ParameterError(f"{what} must be a positive finite number, got {value!r}")
    return arr if arr.ndim else float(arr)


def _fraction(value) -> float:
    eta = _positive(value, "charging efficiency")
    if not (0.5 <= eta <= 1.0):
        raise ParameterError(
            f"charging efficiency {value!r} is out of range; allowed 0.5 to 1 (a fraction, not percent)"
        )
    return float(eta)
