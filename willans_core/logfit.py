"""The bi-directional Willans line fitted to logged drives, second by second.

Per step ``n`` of a logged trip (docs/METHOD.md, "Logged drives"), with the
backward model of Eq. (3.1)-(3.7) (grade from elevation) and the powertrain of
Eq. (3.10)-(3.17), the battery power is

    P_bat,n = P⁺_TR,n/ME + ME·RF·P⁻_TR,n·[v > cutoff] + offset·[moving]
              + P_accy + P_HVAC,n + k_cold·max(T_ref − T_n, 0)

where ``P⁺``/``P⁻`` are the propelling and braking parts of the tractive
power, ``P_HVAC`` is the measured heating and A/C power and ``T_n`` the
battery temperature (ambient where the log has no battery temperature; the
term is 0 where it has neither: the warm model). Without a binding regen
power limit this is linear in ``(1/ME, ME·RF, offset, P_accy, k_cold)``, so
each trip reduces to the sums ``XᵀX, Xᵀy, yᵀy`` of its design matrix
(:class:`TripSums`), trips combine by adding them, and every fit, bootstrap
resample and leave-one-trip-out prediction is computed from sums alone.

Fits use the hard limits of the parameter registry as bounds and accept the
same locks as Auto-fit. The optimum is found by profiling over ``1/ME`` (a
scan, then golden-section search) with a box-constrained least-squares solve
of the other parameters at each step, then polished by solving the normal
equations on the final active set exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from .errors import FitError, ParameterError
from .logs import TripLog, implausible, step_mean
from .params import HARD_LIMITS, PARAMS, TUNED_PARAMETERS
from .powertrain import PowertrainParams, battery_power_w
from .roadload import tractive_coefficients
from .simulation import cycle_sums
from .units import J_PER_WH
from .vehicles import Vehicle

#: Battery temperature below which the cold loss term is drawn [°C]: the cells' usual operating range
#: starts about here, and the shared summer trips (battery 17-31 °C) show no cold effect above it.
COLD_REFERENCE_C = 20.0
#: Hard limits of the cold loss coefficient [W/K].
COLD_LIMITS_W_PER_K = (0.0, 1000.0)
#: The fitted parameters, in the order of intervals and tables.
LOG_PARAMETERS: tuple[str, ...] = (*TUNED_PARAMETERS, "cold_w_per_k")
#: Extra mass (driver, load) a fit or prediction accepts [kg].
EXTRA_MASS_LIMITS_KG = (0.0, 2000.0)
#: Bootstrap resamples of whole trips for the intervals.
BOOTSTRAP_RESAMPLES = 200
#: Tractive braking powers L [W] at which a fitted regen power limit may start: P_regen = RF·max(P_TR, −L), so the
#: limit at the wheel is RF·L (Eq. 3.14). Trips keep their sums for each, so limits are fitted from sums too.
REGEN_LIMIT_GRID_W = np.geomspace(10e3, 200e3, 31)
#: Limits of the grid fitted in full after ranking them by the relaxed problem.
REGEN_LIMIT_SHORTLIST = 3
#: Smallest relative drop of the squared error that makes a fit take a regen limit (the data must say so).
REGEN_LIMIT_MIN_GAIN = 0.01
#: Fewest fitted trips a bootstrap over trips can give intervals from.
MIN_TRIPS_FOR_INTERVALS = 3
#: Interval level of the bootstrap intervals.
INTERVAL_LEVEL = 0.90
_COLUMNS = ("propel", "regen", "moving", "always", "cold")
#: Half-width of the narrow profile scan around a hinted 1/ME (about ±3 points of ME near 90 %).
_U_HINT_HALF_WIDTH = 0.04
_U_LIMITS = (1.0 / HARD_LIMITS["marginal_efficiency"][1], 1.0 / HARD_LIMITS["marginal_efficiency"][0])


class TripInfo(Protocol):
    """What a fit needs to know of a trip besides its sums: a :class:`TripLog`, or a cluster's summary of one."""

    @property
    def name(self) -> str: ...  # noqa: D102

    @property
    def quality(self) -> tuple[str, ...]: ...  # noqa: D102

    @property
    def distance_m(self) -> float: ...  # noqa: D102


@dataclass(frozen=True, kw_only=True)
class LogParams:
    """Powertrain parameters for logged drives: the four of the Willans line, the regen settings and the cold term.

    Parameters
    ----------
    powertrain : PowertrainParams
        ME, offset, accessory load (the base load; measured HVAC comes on top),
        RF, cutoff and regen power limit.
    cold_w_per_k : float
        Extra battery power per kelvin of battery temperature below
        ``cold_reference_c`` [W/K].
    cold_reference_c : float
        Reference battery temperature of the cold term [°C].
    """

    powertrain: PowertrainParams
    cold_w_per_k: float = 0.0
    cold_reference_c: float = COLD_REFERENCE_C

    def __post_init__(self):
        low, high = COLD_LIMITS_W_PER_K
        if not isinstance(self.cold_w_per_k, (int, float)) or not low <= float(self.cold_w_per_k) <= high:
            raise ParameterError(
                f"cold_w_per_k = {self.cold_w_per_k!r} is out of range; allowed {low:g} to {high:g} W/K"
            )
        if not isinstance(self.cold_reference_c, (int, float)) or not -40.0 <= float(self.cold_reference_c) <= 60.0:
            raise ParameterError(f"cold_reference_c = {self.cold_reference_c!r} is out of range; allowed -40 to 60 °C")

    def value(self, name: str) -> float:
        """A parameter by name (SI)."""
        return float(self.cold_w_per_k) if name == "cold_w_per_k" else float(getattr(self.powertrain, name))

    def to_dict(self) -> dict:
        """Public names and units (as ``logs fit --json`` prints them)."""
        return {
            **self.powertrain.to_dict(),
            "cold_w_per_k": float(self.cold_w_per_k),
            "cold_reference_c": float(self.cold_reference_c),
        }

    @classmethod
    def from_dict(cls, values: Mapping) -> LogParams:
        """Inverse of :meth:`to_dict`; raises ParameterError naming what is wrong."""
        from .params import from_public

        if not isinstance(values, Mapping):
            raise ParameterError(f"parameters must be a JSON object, got {type(values).__name__}")
        known = {p.public_name for p in PARAMS.values()} | {"cold_w_per_k", "cold_reference_c"}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(map(repr, unknown[:5]))}; allowed {', '.join(sorted(known))}"
            )
        missing = [p.public_name for p in PARAMS.values() if p.tuned and p.public_name not in values]
        if missing:
            raise ParameterError(f"parameters lack {', '.join(missing)}")
        si = from_public({k: v for k, v in values.items() if k not in ("cold_w_per_k", "cold_reference_c")}, text=False)
        cold = values.get("cold_w_per_k", 0.0)
        ref = values.get("cold_reference_c", COLD_REFERENCE_C)
        for label, v in (("cold_w_per_k", cold), ("cold_reference_c", ref)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{label} must be a finite number, got {v!r:.40}")
        return cls(powertrain=PowertrainParams(**si), cold_w_per_k=float(cold), cold_reference_c=float(ref))


@dataclass(frozen=True, kw_only=True, eq=False)
class TripSums:
    """A trip reduced to the sums its fit and its energies need (sufficient statistics); they add across trips.

    ``xtx``, ``xty`` and ``xsum`` are over the design columns propel, regen,
    moving, always, cold (:data:`_COLUMNS`), weighted by each step's Δt [s];
    ``y`` is the measured battery power less the measured HVAC power [W].
    """

    names: tuple[str, ...]
    xtx: np.ndarray
    xty: np.ndarray
    yty: float
    xsum: np.ndarray
    duration_s: float
    measured_j: float
    measured_sq: float  # Σ P_meas²·Δt [W²·s]
    hvac_j: float
    hvac_sq: float  # Σ P_HVAC²·Δt
    hvac_y: float  # Σ P_HVAC·y·Δt
    hvac_x: np.ndarray  # Σ P_HVAC·x·Δt
    # The regen column with a regen power limit, for each tractive threshold L of REGEN_LIMIT_GRID_W: the column
    # max(P⁻_TR, -L), its products with every column (itself in place of the regen column), y, 1 and HVAC.
    regen_cross: np.ndarray  # (K, 5)
    regen_y: np.ndarray  # (K,)
    regen_sum: np.ndarray  # (K,)
    regen_hvac: np.ndarray  # (K,)

    def __add__(self, other: TripSums) -> TripSums:
        return TripSums(
            names=self.names + other.names,
            **{k: getattr(self, k) + getattr(other, k) for k in _SUM_FIELDS},
        )

    def scaled(self, factor: float) -> TripSums:
        """The sums of ``factor`` copies of these trips (bootstrap weights)."""
        return TripSums(names=self.names, **{k: getattr(self, k) * factor for k in _SUM_FIELDS})

    def with_limit(self, j: int | None) -> TripSums:
        """These sums with the regen column limited at ``REGEN_LIMIT_GRID_W[j]`` (None: no limit)."""
        if j is None:
            return self
        xtx = np.array(self.xtx, dtype=float)
        xtx[1, :] = xtx[:, 1] = self.regen_cross[j]
        xty, xsum, hvac_x = (np.array(a, dtype=float) for a in (self.xty, self.xsum, self.hvac_x))
        xty[1], xsum[1], hvac_x[1] = self.regen_y[j], self.regen_sum[j], self.regen_hvac[j]
        fields = {k: getattr(self, k) for k in _SUM_FIELDS}
        fields.update(xtx=xtx, xty=xty, xsum=xsum, hvac_x=hvac_x)
        return TripSums(names=self.names, **fields)

    def sse(self, theta: np.ndarray) -> float:
        """Σ (P_meas − P_model)²·Δt for column coefficients ``theta`` [W²·s]."""
        return float(self.yty - 2.0 * theta @ self.xty + theta @ self.xtx @ theta)

    def predicted_j(self, theta: np.ndarray) -> float:
        """Predicted battery energy [J] for column coefficients ``theta``."""
        return float(self.xsum @ theta + self.hvac_j)

    def r2(self, theta: np.ndarray) -> float:
        """Per-second R² of battery power."""
        mean = self.measured_j / self.duration_s
        sst = self.measured_sq - mean * mean * self.duration_s
        return 1.0 - self.sse(theta) / sst if sst > 0 else math.nan

    def rmse_w(self, theta: np.ndarray) -> float:
        """Per-second RMSE of battery power [W]."""
        return math.sqrt(max(self.sse(theta), 0.0) / self.duration_s)


_SUM_FIELDS = (
    "regen_cross",
    "regen_y",
    "regen_sum",
    "regen_hvac",
    "xtx",
    "xty",
    "yty",
    "xsum",
    "duration_s",
    "measured_j",
    "measured_sq",
    "hvac_j",
    "hvac_sq",
    "hvac_y",
    "hvac_x",
)


def _mass(vehicle: Vehicle, extra_mass_kg: float) -> float:
    low, high = EXTRA_MASS_LIMITS_KG
    if (
        isinstance(extra_mass_kg, bool)
        or not isinstance(extra_mass_kg, (int, float))
        or not math.isfinite(extra_mass_kg)
    ):
        raise ParameterError(f"extra mass must be a finite number of kg, got {extra_mass_kg!r:.40}")
    if not low <= extra_mass_kg <= high:
        raise ParameterError(f"extra mass {extra_mass_kg:g} kg is out of range; allowed {low:g} to {high:g} kg")
    return vehicle.test_mass_kg + float(extra_mass_kg)


def tractive_power_w(log: TripLog, vehicle: Vehicle, *, extra_mass_kg: float = 0.0) -> np.ndarray:
    """Tractive power per step of a trip [W], Eq. (3.1)-(3.7), with its grade, through the engine's basis."""
    a_n, b, c = vehicle.road_load_si
    coeffs = tractive_coefficients(_mass(vehicle, extra_mass_kg), a_n, b, c)
    return coeffs @ log.cycle.kinematic_basis


def cold_kelvin(log: TripLog, reference_c: float = COLD_REFERENCE_C) -> np.ndarray:
    """``max(T_ref − T, 0)`` per step [K]; zeros where the log has no temperature (the warm model)."""
    temp = log.temperature_c
    if temp is None:
        return np.zeros(log.time_s.size - 1)
    return np.maximum(reference_c - step_mean(temp), 0.0)


def design(
    log: TripLog,
    vehicle: Vehicle,
    *,
    extra_mass_kg: float = 0.0,
    cutoff_mps: float | None = None,
    reference_c: float = COLD_REFERENCE_C,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The per-step design of a trip: ``X`` (N, 5), ``y`` (N,), step weights Δt (N,) and HVAC (N,).

    Columns: ``P⁺_TR``, ``P⁻_TR`` where regen is allowed, moving (1/0), 1, and
    ``max(T_ref − T, 0)``; ``y`` is measured battery power less measured HVAC [W].
    """
    cutoff = vehicle.preset.cutoff_mps if cutoff_mps is None else cutoff_mps
    cycle = log.cycle
    p = tractive_power_w(log, vehicle, extra_mass_kg=extra_mass_kg)
    moving = cycle.moving
    pos = np.where(moving, np.maximum(p, 0.0), 0.0)
    neg = np.where(moving & (cycle.step_speed_mps > cutoff), np.minimum(p, 0.0), 0.0)
    x = np.stack([pos, neg, moving.astype(float), np.ones(p.shape), cold_kelvin(log, reference_c)], axis=1)
    hvac = step_mean(log.hvac_w) if log.hvac_w is not None else np.zeros(p.shape)
    y = step_mean(log.battery_power_w) - hvac
    return x, y, cycle.dt_s, hvac


def trip_sums(
    log: TripLog,
    vehicle: Vehicle,
    *,
    extra_mass_kg: float = 0.0,
    cutoff_mps: float | None = None,
    reference_c: float = COLD_REFERENCE_C,
) -> TripSums:
    """Reduce one trip to its :class:`TripSums`."""
    x, y, w, hvac = design(log, vehicle, extra_mass_kg=extra_mass_kg, cutoff_mps=cutoff_mps, reference_c=reference_c)
    xw = x * w[:, None]
    p = y + hvac
    return TripSums(
        names=(log.name,),
        xtx=xw.T @ x,
        xty=xw.T @ y,
        yty=float((y * w) @ y),
        xsum=xw.sum(axis=0),
        duration_s=float(w.sum()),
        measured_j=float(p @ w),
        measured_sq=float((p * w) @ p),
        hvac_j=float(hvac @ w),
        hvac_sq=float((hvac * w) @ hvac),
        hvac_y=float((hvac * w) @ y),
        hvac_x=xw.T @ hvac,
        **_regen_grid_sums(x, y, w, hvac),
    )


def _regen_grid_sums(x: np.ndarray, y: np.ndarray, w: np.ndarray, hvac: np.ndarray) -> dict:
    """The regen column's sums for every limit of the grid (see :class:`TripSums`)."""
    limited = np.maximum(x[:, 1][None, :], -REGEN_LIMIT_GRID_W[:, None])  # (K, N)
    lw = limited * w
    cross = lw @ x  # (K, 5): products with every column...
    cross[:, 1] = np.einsum("kn,kn->k", lw, limited)  # ...and with itself in the regen column's place
    return {"regen_cross": cross, "regen_y": lw @ y, "regen_sum": lw.sum(axis=1), "regen_hvac": lw @ hvac}


def theta_of(params: LogParams) -> np.ndarray:
    """Column coefficients ``(1/ME, ME·RF, offset, P_accy, k_cold)`` of parameters (no regen limit)."""
    p = params.powertrain
    me = p.marginal_efficiency
    return np.array([1.0 / me, me * p.regen_fraction, p.offset_w, p.accessory_w, params.cold_w_per_k])


# ---------------------------------------------------------------------------------------------- fitting


@dataclass(frozen=True)
class LogBoundHit:
    """A fitted parameter at one of its limits (or held by a lock)."""

    name: str
    kind: str  # "lower", "upper", "locked" or "unidentified"
    value: float
    limit: float

    def to_dict(self) -> dict:
        """Plain JSON."""
        return {"name": self.name, "kind": self.kind, "value": self.value, "limit": self.limit}


@dataclass(frozen=True, kw_only=True, eq=False)
class LogFit:
    """A fit of the Willans line to logged trips."""

    params: LogParams
    theta: np.ndarray
    sse: float
    bounds: tuple[LogBoundHit, ...]
    trips_used: tuple[str, ...]
    trips_excluded: dict = field(default_factory=dict)  # name -> reasons
    limit_index: int | None = None  # index into REGEN_LIMIT_GRID_W of the fitted regen limit (None: no limit)


def _limits(locks: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    out = {name: HARD_LIMITS[name] for name in TUNED_PARAMETERS}
    out["cold_w_per_k"] = COLD_LIMITS_W_PER_K
    for name, value in locks.items():
        if name not in out:
            raise ParameterError(f"cannot lock {name!r}; lockable: {', '.join(LOG_PARAMETERS)}")
        low, high = out[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"lock {name} must be a finite number, got {value!r:.40}")
        if not low <= value <= high:
            raise ParameterError(f"lock {name} = {value:g} is out of range; allowed {low:g} to {high:g}")
        out[name] = (float(value), float(value))
    if all(out[n][0] == out[n][1] for n in LOG_PARAMETERS):
        raise ParameterError("every parameter is locked; unlock at least one to fit")
    return out


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x = b``, by least squares where ``a`` is singular."""
    try:
        return np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(a, b, rcond=None)[0]


def _box_qp(
    h: np.ndarray, g: np.ndarray, low: np.ndarray, high: np.ndarray, warm: tuple | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Minimise ``βᵀHβ − 2gᵀβ`` over ``low ≤ β ≤ high`` (H positive semi-definite, a few dimensions).

    The primal active-set method for bound constraints (Nocedal and Wright,
    *Numerical Optimization*, 2nd ed., §16.5): from a feasible point, solve
    for the free variables with the working set held, step as far as the box
    allows, add the blocking bound, and drop the bound whose multiplier has the
    wrong sign once no step is left. Finite for a convex problem; bounds may
    be infinite, and a variable with ``low == high`` stays there. ``warm``,
    the ``(x, working set)`` a neighbouring problem ended with, is the start
    (a profile's next point usually ends on the same set in one solve).
    Returns the minimiser and its working set (-1 at low, +1 at high, 0 free).
    """
    m = g.size
    fixed = low == high
    if warm is not None:
        x0, at0 = warm
        at = np.where(fixed, -1, at0).astype(int)
        x = np.where(at < 0, low, np.where(at > 0, high, np.clip(x0, low, high)))
    else:
        x = np.where(np.isfinite(low), low, np.where(np.isfinite(high), high, 0.0))
        x = np.where(fixed, low, x)
        at = np.where(np.isfinite(low) | np.isfinite(high) | fixed, np.where(np.isfinite(low), -1, 1), 0)
    scale = np.abs(h).max() * (1.0 + np.abs(x).max()) + np.abs(g).max() + 1e-300
    for _ in range(10 * m + 10):
        free = at == 0
        target = x.copy()
        if free.any():
            hf = h[free]
            rhs = g[free] - hf[:, ~free] @ x[~free]
            target[free] = _solve(hf[:, free], rhs)
        step = target - x
        if np.max(np.abs(step), initial=0.0) <= 1e-13 * (1.0 + np.abs(x).max()):
            grad = h @ x - g  # half the gradient of the objective
            wrong = (~fixed) & (((at < 0) & (grad < -1e-12 * scale)) | ((at > 0) & (grad > 1e-12 * scale)))
            if not wrong.any():
                return x, at
            j = int(np.argmax(np.where(wrong, np.abs(grad), -1.0)))
            at[j] = 0
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            a_low = np.where(free & (step < 0) & (x + step < low), (low - x) / step, np.inf)
            a_high = np.where(free & (step > 0) & (x + step > high), (high - x) / step, np.inf)
        j_low, j_high = int(np.argmin(a_low)), int(np.argmin(a_high))
        alpha, block, side = 1.0, -1, 0
        if a_low[j_low] < alpha:
            alpha, block, side = float(a_low[j_low]), j_low, -1
        if a_high[j_high] < alpha:
            alpha, block, side = float(a_high[j_high]), j_high, 1
        x = x + alpha * step
        if block >= 0:
            x[block] = low[block] if side < 0 else high[block]
            at[block] = side
    return np.clip(x, low, high), at


class _Profile:
    """SSE over the parameters for a fixed ``u = 1/ME``, minimised over (RF, offset, P_accy, k_cold) in their box."""

    def __init__(self, sums: TripSums, limits: Mapping[str, tuple[float, float]], defaults: Mapping[str, float]):
        self.sums = sums
        self.names = ("regen_fraction", "offset_w", "accessory_w", "cold_w_per_k")
        low = np.array([limits[n][0] for n in self.names], dtype=float)
        high = np.array([limits[n][1] for n in self.names], dtype=float)
        self.unidentified: list[str] = []
        diag = np.diag(sums.xtx)
        scale = max(float(diag.max()), 1.0)
        for k, col in ((0, 1), (3, 4)):  # regen column, cold column: no information -> hold at the default
            if diag[col] <= 1e-12 * scale and low[k] != high[k]:
                value = min(max(defaults[self.names[k]], low[k]), high[k])
                low[k] = high[k] = value
                self.unidentified.append(self.names[k])
        self.low, self.high = low, high
        self._warm: tuple | None = None

    def theta(self, u: float, beta: np.ndarray) -> np.ndarray:
        return np.array([u, beta[0] / u, beta[1], beta[2], beta[3]])

    def solve(self, u: float) -> tuple[float, np.ndarray]:
        s = self.sums
        b = np.zeros((5, 4))
        b[1, 0] = 1.0 / u
        b[2, 1] = b[3, 2] = b[4, 3] = 1.0
        a = np.array([u, 0.0, 0.0, 0.0, 0.0])
        h = b.T @ s.xtx @ b
        g = b.T @ (s.xty - s.xtx @ a)
        beta, at = _box_qp(h, g, self.low, self.high, self._warm)
        self._warm = (beta, at)
        return s.sse(self.theta(u, beta)), beta


def _solve_sums(
    sums: TripSums,
    limits: Mapping[str, tuple[float, float]],
    defaults: Mapping[str, float],
    u_hint: float | None = None,
):
    """Column coefficients of the best fit in the box, and the parameters left unidentified."""
    prof = _Profile(sums, limits, defaults)
    me_low, me_high = limits["marginal_efficiency"]
    u_low, u_high = 1.0 / me_high, 1.0 / me_low
    if u_low == u_high:
        _, beta = prof.solve(u_low)
        return prof.theta(u_low, beta), prof.unidentified
    # Fast path: the problem is linear in θ = (u, ME·RF, offset, accessory, cold) with a box on the last three;
    # when that relaxed optimum has ME and RF inside their limits it is the optimum (exact, no search).
    if prof.low[0] != prof.high[0]:
        inf = np.inf
        low = np.array([-inf, -inf, prof.low[1], prof.low[2], prof.low[3]])
        high = np.array([inf, inf, prof.high[1], prof.high[2], prof.high[3]])
        theta, _ = _box_qp(sums.xtx, sums.xty, low, high)
        rf = theta[1] * theta[0]
        if np.all(np.isfinite(theta)) and u_low <= theta[0] <= u_high and prof.low[0] <= rf <= prof.high[0]:
            return theta, prof.unidentified
    # Profile over u: a scan, then Brent's method around the best point, then an exact polish.
    # With a hint (the fit to all trips, for a resample or a left-out trip) the scan is a narrow one around it,
    # widened to the whole range when its best point lies on its edge.
    grid = np.linspace(u_low, u_high, 13)
    if u_hint is not None and u_low < u_hint < u_high:
        narrow = np.linspace(max(u_low, u_hint - _U_HINT_HALF_WIDTH), min(u_high, u_hint + _U_HINT_HALF_WIDTH), 5)
        values = [prof.solve(u)[0] for u in narrow]
        i = int(np.argmin(values))
        if 0 < i < narrow.size - 1 or narrow[i] in (u_low, u_high):
            grid = narrow
        else:
            values = [prof.solve(u)[0] for u in grid]
    else:
        values = [prof.solve(u)[0] for u in grid]
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    seen: dict[float, tuple[float, np.ndarray]] = {}

    def sse_at(u: float) -> float:
        if u not in seen:
            seen[u] = prof.solve(u)
        return seen[u][0]

    u_best = _brent(sse_at, lo, hi, grid[i], values[i], tol=1e-9)
    best_u = min([u_best, lo, hi], key=sse_at)  # the bracket's ends: the optimum may sit on a hard limit
    beta = seen[best_u][1]
    theta = prof.theta(best_u, beta)
    return _polish(sums, prof, theta), prof.unidentified


def _brent(f, a: float, b: float, x: float, fx: float, tol: float = 1e-12, iterations: int = 100) -> float:
    """Minimise ``f`` on ``[a, b]`` from the interior point ``x`` (Brent's method: parabolic steps, golden fallback)."""
    golden = 0.5 * (3.0 - math.sqrt(5.0))
    w = v = x
    fw = fv = fx
    d = e = 0.0
    for _ in range(iterations):
        m = 0.5 * (a + b)
        tol1 = tol * abs(x) + 1e-15
        if abs(x - m) <= 2 * tol1 - 0.5 * (b - a):
            break
        parabolic = False
        if abs(e) > tol1:
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0:
                p = -p
            q = abs(q)
            if abs(p) < abs(0.5 * q * e) and q * (a - x) < p < q * (b - x):
                e, d = d, p / q
                parabolic = True
        if not parabolic:
            e = (b - x) if x < m else (a - x)
            d = golden * e
        u = x + (d if abs(d) >= tol1 else math.copysign(tol1, d))
        fu = f(u)
        if fu <= fx:
            if u < x:
                b = x
            else:
                a = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v in (x, w):
                v, fv = u, fu
    return x


def _polish(sums: TripSums, prof: _Profile, theta: np.ndarray) -> np.ndarray:
    """Solve the normal equations on the active set of a profiled optimum (exact where the set is right)."""
    u = theta[0]
    beta = np.array([theta[1] * u, theta[2], theta[3], theta[4]])
    at_bound = (np.abs(beta - prof.low) < 1e-9 * (1 + np.abs(prof.low))) | (
        np.abs(beta - prof.high) < 1e-9 * (1 + np.abs(prof.high))
    )
    u_low, u_high = _U_LIMITS
    if at_bound[0] or abs(u - u_low) < 1e-9 or abs(u - u_high) < 1e-9:
        return theta  # RF at a bound or ME at a bound: the column ME·RF is no longer free; keep the profile
    free = [0, 1] + [k + 1 for k in (1, 2, 3) if not at_bound[k]]
    fixed = [c for c in range(5) if c not in free]
    out = theta.copy()
    rhs = sums.xty[free] - sums.xtx[np.ix_(free, fixed)] @ out[fixed]
    try:
        out[free] = np.linalg.solve(sums.xtx[np.ix_(free, free)], rhs)
    except np.linalg.LinAlgError:
        return theta
    b = np.array([out[1] * out[0], out[2], out[3], out[4]])
    inside = (u_low <= out[0] <= u_high) and np.all(b >= prof.low - 1e-12) and np.all(b <= prof.high + 1e-12)
    return out if inside and sums.sse(out) <= sums.sse(theta) + 1e-9 * abs(sums.sse(theta)) else theta


def _params_of(theta: np.ndarray, base: PowertrainParams) -> LogParams:
    me = min(max(1.0 / theta[0], HARD_LIMITS["marginal_efficiency"][0]), HARD_LIMITS["marginal_efficiency"][1])
    rf = min(max(theta[1] * theta[0], 0.0), 1.0)
    clip = lambda v, name: min(max(float(v), HARD_LIMITS[name][0]), HARD_LIMITS[name][1])  # noqa: E731
    powertrain = replace(
        base,
        marginal_efficiency=float(me),
        regen_fraction=float(rf),
        offset_w=clip(theta[2], "offset_w"),
        accessory_w=clip(theta[3], "accessory_w"),
    )
    cold = min(max(float(theta[4]), COLD_LIMITS_W_PER_K[0]), COLD_LIMITS_W_PER_K[1])
    return LogParams(powertrain=powertrain, cold_w_per_k=cold)


def fit_sums(
    sums: TripSums,
    *,
    base: PowertrainParams,
    locks: Mapping[str, float] | None = None,
    regen_limit: str | int | None = "none",
    u_hint: float | None = None,
) -> LogFit:
    """Fit the parameters to summed trips (see the module doc).

    Parameters
    ----------
    sums : TripSums
        One or many trips, added.
    base : PowertrainParams
        Supplies the cutoff and the starting values of parameters the data
        cannot identify (RF without braking, the cold term without cold).
    locks : mapping, optional
        Parameters held at a value (SI), names from :data:`LOG_PARAMETERS`.
    regen_limit : {"auto", "none"} or int
        ``"auto"``: try every limit of :data:`REGEN_LIMIT_GRID_W` and keep the
        best when it lowers the squared error by at least
        :data:`REGEN_LIMIT_MIN_GAIN` (the data says so); ``"none"``: no limit;
        an int: that grid index.
    u_hint : float, optional
        ``1/ME`` of a nearby fit (the fit to all trips, for a resample): the
        profile then scans around it first.

    Returns
    -------
    LogFit
    """
    locks = dict(locks or {})
    limits = _limits(locks)
    if sums.duration_s <= 0:
        raise FitError("no seconds to fit")
    if regen_limit == "none" or regen_limit is None:
        return _fit_at(sums, None, base, locks, limits, u_hint)
    if isinstance(regen_limit, int) and not isinstance(regen_limit, bool):
        if not 0 <= regen_limit < REGEN_LIMIT_GRID_W.size:
            raise ParameterError(f"regen limit index {regen_limit} is outside 0..{REGEN_LIMIT_GRID_W.size - 1}")
        return _fit_at(sums, regen_limit, base, locks, limits, u_hint)
    if regen_limit != "auto":
        raise ParameterError(f"regen_limit {regen_limit!r:.40} is not 'auto', 'none' or a grid index")
    free = _fit_at(sums, None, base, locks, limits)
    # Rank the limits by the squared error of the problem relaxed to linear least squares with the box on
    # offset, accessory and cold (one small solve each), then fit the best few in full.
    relaxed = [_relaxed_sse(sums.with_limit(j), limits) for j in range(REGEN_LIMIT_GRID_W.size)]
    shortlist = np.argsort(relaxed, kind="stable")[:REGEN_LIMIT_SHORTLIST]
    fits = [_fit_at(sums, int(j), base, locks, limits) for j in shortlist]
    best = min(fits, key=lambda f: f.sse)
    return best if best.sse < (1.0 - REGEN_LIMIT_MIN_GAIN) * free.sse else free


def _relaxed_sse(sums: TripSums, limits: Mapping[str, tuple[float, float]]) -> float:
    """Squared error of θ fitted with the box on offset, accessory and cold only (ME and RF unbounded)."""
    inf = np.inf
    names = ("offset_w", "accessory_w", "cold_w_per_k")
    low = np.array([-inf, -inf, *(limits[n][0] for n in names)])
    high = np.array([inf, inf, *(limits[n][1] for n in names)])
    return sums.sse(_box_qp(sums.xtx, sums.xty, low, high)[0])


def _fit_at(
    sums: TripSums, j: int | None, base: PowertrainParams, locks: dict, limits: dict, u_hint: float | None = None
) -> LogFit:
    """The fit with the regen column limited at grid index ``j`` (None: no limit)."""
    limited = sums.with_limit(j)
    defaults = {n: float(getattr(base, n)) for n in TUNED_PARAMETERS} | {"cold_w_per_k": 0.0}
    theta, unidentified = _solve_sums(limited, limits, defaults, u_hint)
    params = _params_of(theta, base)
    if locks:  # a locked value comes back exactly as given, not through 1/(1/ME)
        exact = {k: float(v) for k, v in locks.items() if k != "cold_w_per_k"}
        params = LogParams(
            powertrain=replace(params.powertrain, **exact),
            cold_w_per_k=float(locks.get("cold_w_per_k", params.cold_w_per_k)),
        )
    rf = params.powertrain.regen_fraction
    max_regen_w = float(rf * REGEN_LIMIT_GRID_W[j]) if j is not None and rf > 0 else math.inf
    params = replace(params, powertrain=replace(params.powertrain, max_regen_w=max_regen_w))
    hits = []
    for name in LOG_PARAMETERS:
        value = params.value(name)
        low, high = limits[name]
        if name in locks:
            hits.append(LogBoundHit(name, "locked", value, value))
        elif name in unidentified:
            hits.append(LogBoundHit(name, "unidentified", value, value))
        elif abs(value - low) <= 1e-9 * (1 + abs(low)):
            hits.append(LogBoundHit(name, "lower", value, low))
        elif abs(value - high) <= 1e-9 * (1 + abs(high)):
            hits.append(LogBoundHit(name, "upper", value, high))
    theta = theta_of(params)
    return LogFit(
        params=params,
        theta=theta,
        sse=limited.sse(theta),
        bounds=tuple(hits),
        trips_used=sums.names,
        limit_index=j if max_regen_w < math.inf else None,
    )


# ---------------------------------------------------------------------------------------------- results


@dataclass(frozen=True, kw_only=True)
class TripResult:
    """One trip's measured and predicted battery energy and per-second fit."""

    name: str
    measured_wh: float
    predicted_wh: float
    error_pct: float
    r2: float
    rmse_w: float
    distance_km: float
    quality: tuple[str, ...] = ()
    used_in_fit: bool = True

    def to_dict(self) -> dict:
        """Plain JSON (the CLI's ``trips`` rows)."""
        return {
            "file": self.name,
            "measured_wh": self.measured_wh,
            "predicted_wh": self.predicted_wh,
            "error_pct": self.error_pct,
            "r2": self.r2,
            "rmse_w": self.rmse_w,
            "distance_km": self.distance_km,
            "quality": list(self.quality),
            "used_in_fit": self.used_in_fit,
        }


def _trip_result(log: TripInfo, sums: TripSums, theta: np.ndarray, used: bool = True) -> TripResult:
    measured = sums.measured_j / J_PER_WH
    predicted = sums.predicted_j(theta) / J_PER_WH
    err = 100.0 * (predicted - measured) / measured if measured > 0 else math.nan
    return TripResult(
        name=log.name,
        measured_wh=measured,
        predicted_wh=predicted,
        error_pct=err,
        r2=sums.r2(theta),
        rmse_w=sums.rmse_w(theta),
        distance_km=log.distance_m / 1000.0,
        quality=log.quality,
        used_in_fit=used,
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class TripPrediction:
    """A trip predicted with given parameters, with its per-step traces for plots."""

    result: TripResult
    time_s: np.ndarray
    speed_mps: np.ndarray
    p_tractive_w: np.ndarray
    p_measured_w: np.ndarray
    p_predicted_w: np.ndarray
    hvac_w: np.ndarray
    energy_engine_wh: float  # the engine's energy (CycleSums) plus HVAC and cold: equals the sum of the trace


def predict_trip(log: TripLog, vehicle: Vehicle, params: LogParams, *, extra_mass_kg: float = 0.0) -> TripPrediction:
    """Predict one trip second by second and compare with its measured battery power.

    The energy comes from the one energy engine (:class:`~willans_core.simulation.CycleSums`
    of the trip's cycle with its grade) plus the measured HVAC and the cold
    term; the traces from the per-step reference kernel
    :func:`~willans_core.powertrain.battery_power_w` (they agree to rounding).
    """
    p = params.powertrain
    mass = _mass(vehicle, extra_mass_kg)
    a_n, b, c = vehicle.road_load_si
    cycle = log.cycle
    p_tr = tractive_power_w(log, vehicle, extra_mass_kg=extra_mass_kg)
    p_bat, _ = battery_power_w(p_tr, cycle.step_speed_mps, cycle.moving, **p.as_dict())
    hvac = step_mean(log.hvac_w) if log.hvac_w is not None else np.zeros(p_tr.shape)
    cold = params.cold_w_per_k * cold_kelvin(log, params.cold_reference_c)
    predicted = p_bat + hvac + cold
    measured = step_mean(log.battery_power_w)
    w = cycle.dt_s
    engine = cycle_sums(cycle, mass_kg=mass, a_n=a_n, b_n_per_mps=b, c_n_per_mps2=c, cutoff_mps=p.cutoff_mps)
    engine_j = (
        float(engine.battery_j(p.marginal_efficiency, p.offset_w, p.accessory_w, p.regen_fraction, p.max_regen_w))
        + float(hvac @ w)
        + float(cold @ w)
    )
    measured_wh = float(measured @ w) / J_PER_WH
    predicted_wh = engine_j / J_PER_WH
    resid = measured - predicted
    sst = float(((measured - (measured @ w) / w.sum()) ** 2) @ w)
    result = TripResult(
        name=log.name,
        measured_wh=measured_wh,
        predicted_wh=predicted_wh,
        error_pct=100.0 * (predicted_wh - measured_wh) / measured_wh if measured_wh > 0 else math.nan,
        r2=1.0 - float((resid**2) @ w) / sst if sst > 0 else math.nan,
        rmse_w=math.sqrt(float((resid**2) @ w) / float(w.sum())),
        distance_km=log.distance_m / 1000.0,
        quality=log.quality,
    )
    return TripPrediction(
        result=result,
        time_s=cycle.time_s[1:],
        speed_mps=cycle.step_speed_mps,
        p_tractive_w=p_tr,
        p_measured_w=measured,
        p_predicted_w=predicted,
        hvac_w=hvac,
        energy_engine_wh=predicted_wh,
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class LogsFitReport:
    """Everything ``logs fit`` reports: the fit, intervals, per-trip and leave-one-trip-out results."""

    fit: LogFit
    intervals: dict  # name -> (low, high), bootstrap over trips, holding the fitted value; {} under 3 trips
    trips: tuple[TripResult, ...]
    leave_one_out: tuple[TripResult, ...]
    resamples: int
    level: float = INTERVAL_LEVEL

    def to_dict(self) -> dict:
        """Plain JSON: ``params`` (what ``logs predict --params`` takes), intervals, trips, leave-one-out."""
        loo = [t for t in self.leave_one_out if math.isfinite(t.error_pct)]
        abs_err = np.abs([t.error_pct for t in loo]) if loo else np.array([math.nan])
        return {
            "params": self.fit.params.to_dict(),
            "intervals": {
                k: {
                    "low": v[0],
                    "high": v[1],
                    "level": self.level,
                    "method": "bootstrap over trips",
                    "resamples": self.resamples,
                }
                for k, v in self.intervals.items()
            },
            "intervals_note": ""
            if self.intervals
            else f"intervals need at least {MIN_TRIPS_FOR_INTERVALS} fitted trips (a bootstrap over trips)",
            "bounds": [h.to_dict() for h in self.fit.bounds],
            "trips_used": list(self.fit.trips_used),
            "trips_excluded": dict(self.fit.trips_excluded),
            "trips": [t.to_dict() for t in self.trips],
            "leave_one_out": {
                "trips": [t.to_dict() for t in self.leave_one_out],
                "median_abs_error_pct": float(np.median(abs_err)),
                "p90_abs_error_pct": float(np.percentile(abs_err, 90)),
                "median_r2": float(np.median([t.r2 for t in self.leave_one_out])) if self.leave_one_out else math.nan,
            },
        }


def fit_logs(
    logs: Sequence[TripInfo],
    vehicle: Vehicle,
    *,
    extra_mass_kg: float = 0.0,
    locks: Mapping[str, float] | None = None,
    base: PowertrainParams | None = None,
    exclude_implausible: bool = True,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
    sums: Sequence[TripSums] | None = None,
    regen_limit: str = "none",
) -> LogsFitReport:
    """Fit ME, RF, offset, accessory load and the cold term to logged trips, with intervals and cross-validation.

    Parameters
    ----------
    logs : sequence of TripLog
        The trips (one or many).
    vehicle : Vehicle
        Road load and test mass.
    extra_mass_kg : float
        Driver and load on top of the test mass [kg].
    locks : mapping, optional
        Parameters held at a value (SI), names from :data:`LOG_PARAMETERS`.
    base : PowertrainParams, optional
        Cutoff and the values of parameters the data cannot identify; the vehicle's preset by default.
    exclude_implausible : bool
        Keep trips whose data contradict themselves (:func:`~willans_core.logs.implausible`)
        out of the fit; they are still predicted and reported.
    resamples : int
        Bootstrap resamples of whole trips (seconds within a trip are not independent).
    seed : int
        Seed of the bootstrap (the report is deterministic).
    sums : sequence of TripSums, optional
        Precomputed sums of ``logs`` (for example from :mod:`willans_core.logs_dask`).
    regen_limit : {"none", "auto"}
        Assume no regen power limit (the default), or fit one where the data
        says so (see :func:`fit_sums`; each leave-one-out fit then searches too).

    Returns
    -------
    LogsFitReport
    """
    if not logs:
        raise FitError("no trips to fit; give at least one logged trip")
    base = vehicle.preset if base is None else base
    if sums is None:
        if not all(isinstance(log, TripLog) for log in logs):
            raise FitError("trip summaries need their sums: pass sums=[...] with them")
        all_sums = [
            trip_sums(log, vehicle, extra_mass_kg=extra_mass_kg, cutoff_mps=base.cutoff_mps)
            for log in logs
            if isinstance(log, TripLog)
        ]
    else:
        all_sums = list(sums)
        if len(all_sums) != len(logs):
            raise FitError(f"{len(all_sums)} sums for {len(logs)} trips")
    excluded = {log.name: implausible(log) for log in logs if exclude_implausible and implausible(log)}
    used = [i for i, log in enumerate(logs) if log.name not in excluded]
    if not used:
        raise FitError(
            f"every trip is implausible ({'; '.join(f'{k}: {v[0]}' for k, v in list(excluded.items())[:3])})"
        )
    total = _total([all_sums[i] for i in used])
    fit = fit_sums(total, base=base, locks=locks, regen_limit=regen_limit)
    fit = replace(fit, trips_excluded=excluded)
    trips = tuple(
        _trip_result(log, s.with_limit(fit.limit_index), fit.theta, log.name not in excluded)
        for log, s in zip(logs, all_sums, strict=True)
    )
    loo = []
    for i, log in enumerate(logs):
        rest = [all_sums[j] for j in used if j != i]
        if not rest:
            continue
        held_out = fit_sums(_total(rest), base=base, locks=locks, regen_limit=regen_limit, u_hint=fit.theta[0])
        loo.append(
            _trip_result(log, all_sums[i].with_limit(held_out.limit_index), held_out.theta, log.name not in excluded)
        )
    intervals = _bootstrap([all_sums[i] for i in used], fit, base, locks, resamples, seed)
    return LogsFitReport(fit=fit, intervals=intervals, trips=trips, leave_one_out=tuple(loo), resamples=resamples)


def _total(sums: Sequence[TripSums]) -> TripSums:
    total = sums[0]
    for s in sums[1:]:
        total = total + s
    return total


def _bootstrap(sums, fit: LogFit, base, locks, resamples: int, seed: int) -> dict:
    """Percentile intervals over resampled trips, widened to hold the fitted value where it sits outside."""
    n = len(sums)
    if n < MIN_TRIPS_FOR_INTERVALS or resamples < 1:
        return {}
    rng = np.random.default_rng(seed)
    stack = {k: np.array([getattr(s, k) for s in sums]) for k in _SUM_FIELDS}
    values: dict[str, list[float]] = {name: [] for name in LOG_PARAMETERS}
    for _ in range(resamples):
        counts = np.bincount(rng.integers(0, n, n), minlength=n).astype(float)
        weighted: dict = {k: np.tensordot(counts, v, axes=1) for k, v in stack.items()}
        resample = TripSums(names=(), **weighted)
        # The regen limit stays where the fit to all trips put it: intervals are conditional on it.
        params = fit_sums(resample, base=base, locks=locks, regen_limit=fit.limit_index, u_hint=fit.theta[0]).params
        for name in LOG_PARAMETERS:
            values[name].append(params.value(name))
    tail = 100.0 * (1.0 - INTERVAL_LEVEL) / 2.0
    out = {}
    for name, vals in values.items():
        low, high = np.percentile(vals, [tail, 100.0 - tail])
        point = fit.params.value(name)
        out[name] = (float(min(low, point)), float(max(high, point)))
    return out
