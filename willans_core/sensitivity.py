"""Transfer function and sensitivity, Eq. (4.2)-(4.8).

With cycle averages P̄_TR+ = E_TR+/t_cyc and P̄_TR- = E_TR-/t_cyc (negative),

    P_bat,net = P̄_TR+/ME + α·RF·P̄_TR-·ME + β·offset + P_accy        (4.3)

with α the share of braking tractive energy in regen-active steps (4.4) and
β the share of time moving (4.5), computed per vehicle and cycle. Sweeps
evaluate the full 1 Hz model exactly (through :class:`CycleSums`), not only
the linear formula, so a power limit that starts to bind is seen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .cycles import load_cycle
from .errors import ParameterError
from .netline import CITY_HIGHWAY, line_through
from .powertrain import HARD_LIMITS, SWEEP_RANGES, TUNED_PARAMETERS, PowertrainParams
from .simulation import simulate, vehicle_cycle_sums
from .vehicles import Vehicle


@dataclass(frozen=True, kw_only=True)
class TransferFunction:
    """Eq. (4.3) for one vehicle and cycle; powers in kW."""

    cycle: str
    propel_kw: float
    brake_kw: float
    alpha: float
    beta: float

    def battery_kw(self, marginal_efficiency, offset_w, accessory_w, regen_fraction):
        """Cycle-average net battery power from Eq. (4.3) [kW] (α held fixed)."""
        me = np.asarray(marginal_efficiency, dtype=float)
        return (
            self.propel_kw / me
            + self.alpha * np.asarray(regen_fraction) * self.brake_kw * me
            + self.beta * np.asarray(offset_w) / 1000.0
            + np.asarray(accessory_w) / 1000.0
        )

    def derivatives(self, params: PowertrainParams) -> dict[str, float]:
        """Analytic partial derivatives of P_bat,net, Eq. (4.5)-(4.8).

        Units: kW per unit of ME (fraction), kW per W of offset and accessory
        (so ∂/∂accessory is exactly 0.001 kW/W = 1 W/W), kW per unit of RF.
        """
        me, rf = params.marginal_efficiency, params.regen_fraction
        return {
            "marginal_efficiency": self.alpha * rf * self.brake_kw - self.propel_kw / me**2,
            "offset_w": self.beta / 1000.0,
            "accessory_w": 1.0 / 1000.0,
            "regen_fraction": self.alpha * self.brake_kw * me,
        }

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "cycle": self.cycle,
            "propel_kw": self.propel_kw,
            "brake_kw": self.brake_kw,
            "alpha": self.alpha,
            "beta": self.beta,
        }


def transfer_function(
    vehicle: Vehicle, cycle_id: str, params: PowertrainParams | None = None, *, grade_pct: float = 0.0
) -> TransferFunction:
    """α, β and the cycle-average tractive powers of one vehicle on one cycle."""
    energies = simulate(vehicle, load_cycle(cycle_id), params, grade_pct=grade_pct).energies
    t = energies.duration_s * 1000.0
    return TransferFunction(
        cycle=cycle_id,
        propel_kw=float(energies.tractive_propel_j) / t,
        brake_kw=float(energies.tractive_brake_j) / t,
        alpha=float(energies.alpha),
        beta=float(energies.beta),
    )


def default_sweep_values(parameter: str, points: int = 41) -> np.ndarray:
    """Evenly spaced values over the docs/METHOD.md §7 sweep range of a parameter."""
    _check_parameter(parameter)
    low, high = SWEEP_RANGES[parameter]
    return np.linspace(low, high, points)


def _check_parameter(parameter: str) -> None:
    if parameter not in TUNED_PARAMETERS:
        raise ParameterError(f"unknown parameter {parameter!r}; allowed: {', '.join(TUNED_PARAMETERS)}")


@dataclass(frozen=True, kw_only=True, eq=False)
class Sweep:
    """One parameter swept with the others held; per cycle arrays over ``values``."""

    parameter: str
    values: np.ndarray
    base: PowertrainParams
    cycles: tuple[str, ...]
    tractive_kw: dict
    base_battery_kw: dict
    battery_kw: dict
    linear_battery_kw: dict
    marginal_efficiency_net: np.ndarray | None  # None with fewer than two cycles (no net line)
    offset_net_kw: np.ndarray | None
    base_marginal_efficiency_net: float | None
    base_offset_net_kw: float | None

    def change_kw(self, cycle: str) -> np.ndarray:
        """Change of cycle-average net battery power from the base [kW]."""
        return self.battery_kw[cycle] - self.base_battery_kw[cycle]

    def as_rows(self) -> list[dict]:
        """One row per value and cycle (the CLI's ``sensitivity`` layout)."""
        rows = []
        for i, value in enumerate(self.values):
            for cycle in self.cycles:
                rows.append(
                    {
                        "value": float(value),
                        "cycle": cycle,
                        "battery_kw_cycle_avg": float(self.battery_kw[cycle][i]),
                        "change_kw": float(self.change_kw(cycle)[i]),
                        "marginal_efficiency_net": None
                        if self.marginal_efficiency_net is None
                        else float(self.marginal_efficiency_net[i]),
                        "offset_net_kw": None if self.offset_net_kw is None else float(self.offset_net_kw[i]),
                    }
                )
        return rows


def sweep(
    vehicle: Vehicle,
    parameter: str,
    values=None,
    params: PowertrainParams | None = None,
    cycles: Sequence[str] = CITY_HIGHWAY,
    *,
    grade_pct: float = 0.0,
) -> Sweep:
    """Sweep one of the four parameters, the others held at ``params``.

    Returns the exact cycle-average net battery power per cycle, the Eq. (4.3)
    value with α held at the base, and the moved model net line.
    """
    _check_parameter(parameter)
    base = vehicle.preset if params is None else params
    values = default_sweep_values(parameter) if values is None else np.asarray(values, dtype=float).ravel()
    low, high = HARD_LIMITS[parameter]
    bad = values[~np.isfinite(values) | (values < low) | (values > high)]
    if bad.size:
        raise ParameterError(f"{parameter} value {bad[0]:g} is out of range; allowed {low:g} to {high:g}")
    args = {name: getattr(base, name) for name in TUNED_PARAMETERS}
    swept = dict(args)
    swept[parameter] = values
    tractive, base_kw, battery, linear = {}, {}, {}, {}
    for cycle_id in cycles:
        sums = vehicle_cycle_sums(vehicle, load_cycle(cycle_id), cutoff_mps=base.cutoff_mps, grade_pct=grade_pct)
        tractive[cycle_id] = float(sums.tractive_kw)
        base_kw[cycle_id] = float(sums.battery_kw(**args, max_regen_w=base.max_regen_w))
        battery[cycle_id] = np.broadcast_to(sums.battery_kw(**swept, max_regen_w=base.max_regen_w), values.shape).copy()
        tf = transfer_function(vehicle, cycle_id, base, grade_pct=grade_pct)
        linear[cycle_id] = np.broadcast_to(tf.battery_kw(**swept), values.shape).copy()
    x = np.array([tractive[c] for c in cycles])
    # A net line needs two cycles of different tractive power: without them these stay None.
    me_net: np.ndarray | None = None
    offset: np.ndarray | None = None
    base_me_net: float | None = None
    base_offset: float | None = None
    if len(cycles) >= 2 and np.ptp(x) > 0:
        slope, offset = line_through(
            np.broadcast_to(x, values.shape + x.shape), np.stack([battery[c] for c in cycles], -1)
        )
        base_slope, base_intercept = line_through(x, np.array([base_kw[c] for c in cycles]))
        me_net, base_me_net, base_offset = 1.0 / slope, float(1.0 / base_slope), float(base_intercept)
        me_net.setflags(write=False)
        offset.setflags(write=False)
    for arr in (*battery.values(), *linear.values(), values):
        arr.setflags(write=False)
    return Sweep(
        parameter=parameter,
        values=values,
        base=base,
        cycles=tuple(cycles),
        tractive_kw=tractive,
        base_battery_kw=base_kw,
        battery_kw=battery,
        linear_battery_kw=linear,
        marginal_efficiency_net=me_net,
        offset_net_kw=offset,
        base_marginal_efficiency_net=base_me_net,
        base_offset_net_kw=base_offset,
    )


def finite_difference(
    vehicle: Vehicle, cycle_id: str, params: PowertrainParams, parameter: str, *, rel_step: float = 1e-6
) -> float:
    """Central finite difference of the full 1 Hz simulation's P_bat,net [kW per unit]."""
    _check_parameter(parameter)
    from dataclasses import replace

    value = getattr(params, parameter)
    h = rel_step * max(abs(value), 1.0)
    low, high = HARD_LIMITS[parameter]
    lo, hi = max(low, value - h), min(high, value + h)
    cycle = load_cycle(cycle_id)
    f_hi = float(simulate(vehicle, cycle, replace(params, **{parameter: hi})).energies.battery_kw_cycle_avg)
    f_lo = float(simulate(vehicle, cycle, replace(params, **{parameter: lo})).energies.battery_kw_cycle_avg)
    if math.isclose(hi, lo):
        raise ParameterError(f"cannot difference {parameter} at {value:g}")
    return (f_hi - f_lo) / (hi - lo)
