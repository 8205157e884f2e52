"""The net Willans line: cycle-average battery power against tractive power.

Each cycle gives a point (P_TR,net, P_bat,cyc) (Eq. 3.24-3.25). Two points
define the line exactly; three or more are fitted by least squares with R².
``slope = ΔP_bat/ΔP_TR``, ``ME_net = 1/slope``, ``offset_net = P_bat - slope·P_TR``
(docs/METHOD.md §4). ME_net above 100 % happens and is not an error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import guards as _guards
from .cycles import load_cycle
from .epa import battery_kw_cycle_avg, require_epa_dc_wh_per_mi
from .errors import FitError
from .powertrain import PowertrainParams
from .simulation import simulate
from .vehicles import Vehicle

#: The two EPA points of the net line: City (UDDS) and Highway (HWFET).
CITY_HIGHWAY = ("udds", "hwfet")


@dataclass(frozen=True, kw_only=True)
class NetPoint:
    """One cycle's point on a net Willans line [kW]."""

    cycle: str
    tractive_kw: float
    battery_kw: float


@dataclass(frozen=True, kw_only=True)
class NetLine:
    """A net Willans line ``P_bat = slope·P_TR + offset`` [kW]."""

    points: tuple[NetPoint, ...]
    slope: float
    offset_net_kw: float
    r2: float

    @property
    def marginal_efficiency_net(self) -> float:
        """``ME_net = 1/slope`` (a fraction; may exceed 1)."""
        return 1.0 / self.slope

    def battery_kw(self, tractive_kw):
        """Battery power on the line at a tractive power [kW]."""
        return self.slope * np.asarray(tractive_kw, dtype=float) + self.offset_net_kw

    def to_dict(self) -> dict:
        """JSON-ready form (the CLI's ``netline`` layout)."""
        return {
            "points": [
                {"cycle": p.cycle, "tractive_kw": p.tractive_kw, "battery_kw": p.battery_kw} for p in self.points
            ],
            "slope": self.slope,
            "marginal_efficiency_net": self.marginal_efficiency_net,
            "offset_net_kw": self.offset_net_kw,
            "r2": self.r2,
        }


def fit_line(points: Sequence[NetPoint]) -> NetLine:
    """Fit the net line through two points exactly, or three or more by least squares.

    Raises
    ------
    FitError
        With fewer than two points, or when all points share one tractive power.
    """
    if len(points) < 2:
        raise FitError(f"a net Willans line needs at least 2 cycles, got {len(points)}")
    _guards.check_finite_points(points)
    # A handful of points: plain floats are faster than numpy here (equal to rounding).
    x = [float(p.tractive_kw) for p in points]
    y = [float(p.battery_kw) for p in points]
    if max(x) - min(x) <= 1e-12 * max(1.0, max(abs(v) for v in x)):
        raise FitError("the cycles have the same net tractive power; choose cycles of different speeds")
    n = len(x)
    xm, ym = sum(x) / n, sum(y) / n
    dx = [v - xm for v in x]
    dy = [v - ym for v in y]
    slope = sum(a * b for a, b in zip(dx, dy, strict=True)) / sum(a * a for a in dx)
    offset = ym - slope * xm
    residual = [yi - (slope * xi + offset) for xi, yi in zip(x, y, strict=True)]
    ss_tot = sum(d * d for d in dy)
    r2 = 1.0 - sum(r * r for r in residual) / ss_tot if ss_tot > 0 else 1.0
    if not (math.isfinite(slope) and math.isfinite(offset)) or slope == 0.0:
        raise FitError(
            f"the points give no usable line (slope {slope!r}, offset {offset!r} kW): battery power must change with "
            "tractive power; choose cycles of different speeds with measured energies"
        )
    return NetLine(points=tuple(points), slope=float(slope), offset_net_kw=float(offset), r2=r2)


def line_through(x, y):
    """Least-squares slope and intercept of ``y`` on ``x`` along the last axis (batched)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    xm = x.mean(axis=-1, keepdims=True)
    ym = y.mean(axis=-1, keepdims=True)
    dx = x - xm
    slope = (dx * (y - ym)).sum(axis=-1) / (dx * dx).sum(axis=-1)
    offset = ym[..., 0] - slope * xm[..., 0]
    return slope, offset


def epa_points(vehicle: Vehicle, cycles: Sequence[str] = CITY_HIGHWAY, *, grade_pct: float = 0.0) -> list[NetPoint]:
    """EPA net-line points: model net tractive power, EPA battery power."""
    points = []
    for cycle_id in cycles:
        cycle = load_cycle(cycle_id)
        wh_per_mi = require_epa_dc_wh_per_mi(vehicle, cycle_id)
        tractive = simulate(vehicle, cycle, grade_pct=grade_pct).energies.tractive_kw_cycle_avg
        points.append(
            NetPoint(cycle=cycle_id, tractive_kw=float(tractive), battery_kw=battery_kw_cycle_avg(wh_per_mi, cycle))
        )
    return points


def model_points(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    cycles: Sequence[str] = CITY_HIGHWAY,
    *,
    grade_pct: float = 0.0,
) -> list[NetPoint]:
    """Model net-line points from the simulated net battery energy per cycle."""
    points = []
    for cycle_id in cycles:
        energies = simulate(vehicle, load_cycle(cycle_id), params, grade_pct=grade_pct).energies
        points.append(
            NetPoint(
                cycle=cycle_id,
                tractive_kw=float(energies.tractive_kw_cycle_avg),
                battery_kw=float(energies.battery_kw_cycle_avg),
            )
        )
    return points


def epa_net_line(vehicle: Vehicle, cycles: Sequence[str] = CITY_HIGHWAY, *, grade_pct: float = 0.0) -> NetLine:
    """The EPA net Willans line of a vehicle."""
    _guards.check_type(vehicle, Vehicle, "vehicle")
    cycles = _guards.check_cycle_ids(cycles, what="a net Willans line")
    grade_pct = _guards.check_grade(grade_pct)
    return fit_line(epa_points(vehicle, cycles, grade_pct=grade_pct))


def model_net_line(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    cycles: Sequence[str] = CITY_HIGHWAY,
    *,
    grade_pct: float = 0.0,
) -> NetLine:
    """The model net Willans line of a vehicle with the given parameters."""
    _guards.check_type(vehicle, Vehicle, "vehicle")
    cycles = _guards.check_cycle_ids(cycles, what="a net Willans line")
    grade_pct = _guards.check_grade(grade_pct)
    if params is not None:
        _guards.check_type(params, PowertrainParams, "params")
    return fit_line(model_points(vehicle, params, cycles, grade_pct=grade_pct))
