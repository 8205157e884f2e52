"""How sure are we? Parameter and prediction uncertainty from EPA's test-to-test spread.

Two EPA numbers (City and Highway energy) cannot pin down four parameters: every (ME, RF) has
exactly one (offset, accessory) that hits both (:func:`~willans_core.fitting.exact_fit_family`).
This module asks how much the answer moves when the EPA numbers move by their measured
test-to-test spread (``assets/vehicles/epa_repeat_spread.csv``, built by
``tools/build_spread.py``), and, for catalogue vehicles, by the unknown charging efficiency.

The method is a Bayesian posterior computed by Monte Carlo over the exact-fit family
(docs/METHOD.md "Uncertainty"):

* prior: ME, offset, accessory and RF independent and uniform over their plausible ranges
  (docs/METHOD.md §5); for catalogue vehicles ``η_chrg`` uniform over the 85-92 % band scaled to the
  vehicle's value (:func:`charge_efficiency_band`), otherwise known;
* likelihood: each EPA City/Highway value is the true energy times ``exp(ε)``, ``ε`` bivariate
  normal with the measured per-test spread and City-Highway correlation;
* draws: (ME, RF) uniform over the plausible box, ``η`` from its prior, ``ε`` from the
  likelihood; the perturbed targets give the exact (offset, accessory) by the 2×2 solve; a draw
  is kept when offset and accessory land in their plausible ranges, with weight
  ``E_City·E_Highway`` (the Jacobian of the map from (offset, accessory) to log energies, which
  makes the kept, weighted draws the posterior exactly);
* a third measured cycle (the Model X's US06) multiplies each weight by its likelihood
  (importance weighting), which narrows what it can.

Everything is vectorised over draws (axis 0) and vehicles (axis 1); results are deterministic
given the seed.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from .assets import read_rows
from .cycles import Cycle, load_cycle
from .epa import epa_dc_wh_per_mi, require_epa_dc_wh_per_mi
from .errors import AssetError, FitError, ParameterError
from .netline import CITY_HIGHWAY, line_through
from .params import REGISTRY, TUNED_PARAMETERS
from .powertrain import PLAUSIBLE_RANGES, PowertrainParams
from .simulation import cycle_sums, vehicle_arrays, vehicle_cycle_sums
from .units import J_PER_WH, WH_PER_GALLON_EQUIVALENT
from .vehicles import (
    CATALOGUE_ID_PREFIX,
    DEFAULT_CHARGE_EFFICIENCY,
    PLAUSIBLE_CHARGE_EFFICIENCY,
    VEHICLES_DIR,
    Vehicle,
)

if TYPE_CHECKING:
    from .fleet import FleetResults

SPREAD_FILE = VEHICLES_DIR / "epa_repeat_spread.csv"
#: Default level of every interval.
DEFAULT_LEVEL = 0.9
#: Allowed levels.
LEVEL_LIMITS = (0.5, 0.99)
#: Monte Carlo draws for one vehicle, and per vehicle in a fleet run.
DEFAULT_SAMPLES = 40_000
FLEET_SAMPLES = 6_000
SAMPLE_LIMITS = (1_000, 1_000_000)
#: Below this many kept draws a vehicle's intervals are not reported (the plausible family is too thin).
MIN_ACCEPTED = 100
#: Allowed test-to-test spread a user may give [%].
SPREAD_LIMITS_PCT = (0.0, 20.0)
#: Quantities with intervals: the four tuned parameters and the net line's ME_net and offset_net.
QUANTITIES = (*TUNED_PARAMETERS, "marginal_efficiency_net", "offset_net_kw")


def quantity_labels(registry=REGISTRY) -> dict[str, str]:
    """Label each quantity with intervals for tables.

    The tuned parameters' labels come from ``registry`` (with their public unit, none for a
    fraction), then the net line's.
    """
    tuned = {
        p.name: p.short_label if p.public_unit == "fraction" else f"{p.short_label} [{p.public_unit}]"
        for p in registry
        if p.tuned
    }
    return {**tuned, "marginal_efficiency_net": "ME_net", "offset_net_kw": "offset_net [kW]"}


#: Short labels for tables.
LABELS = quantity_labels()
_FITTED = TUNED_PARAMETERS
#: Draws per block of a batch (bounds memory: a few arrays of this many floats).
_BLOCK_ELEMENTS = 1 << 15


@dataclass(frozen=True, kw_only=True)
class Spread:
    """Test-to-test spread of one EPA test: the CV of City and Highway energy [%] and their correlation."""

    city_pct: float
    highway_pct: float
    correlation: float = 0.0
    source: str = "user"

    def __post_init__(self):
        low, high = SPREAD_LIMITS_PCT
        for name in ("city_pct", "highway_pct"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"spread {name} must be a number, got {value!r}")
            if not low <= value <= high:
                raise ParameterError(f"spread {name} = {value:g} % is out of range; allowed {low:g} to {high:g} %")
        if not (isinstance(self.correlation, (int, float)) and -1.0 < self.correlation < 1.0):
            raise ParameterError(f"spread correlation = {self.correlation!r} is out of range; allowed -1 to 1 (open)")

    @property
    def pct(self) -> dict:
        """``{"udds": City %, "hwfet": Highway %}``."""
        return {"udds": self.city_pct, "hwfet": self.highway_pct}

    def covariance(self) -> np.ndarray:
        """2×2 covariance of the log errors (City, Highway)."""
        s = np.array([self.city_pct, self.highway_pct]) / 100.0
        r = self.correlation
        return np.array([[s[0] ** 2, r * s[0] * s[1]], [r * s[0] * s[1], s[1] ** 2]])

    def as_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "city_pct": self.city_pct,
            "highway_pct": self.highway_pct,
            "correlation": self.correlation,
            "source": self.source,
        }


@lru_cache(maxsize=1)
def spread_table() -> tuple[dict, ...]:
    """The shipped spread table (``epa_repeat_spread.csv``), numbers as float/int."""
    rows = read_rows(SPREAD_FILE, "spread asset", allow_empty=True)
    out = []
    for line, row in enumerate(rows, start=2):
        try:
            clean = {"scope": row["scope"], "cycle": row["cycle"]}
            for key in ("groups", "tests", "test_vehicles", "dof", "excluded_groups", "city_highway_pairs"):
                clean[key] = int(row[key])
            for key in ("median_cv_pct", "pooled_cv_pct", "max_range_pct", "city_highway_correlation"):
                clean[key] = float(row[key])
        except (KeyError, TypeError, ValueError):
            raise AssetError(f"spread asset {SPREAD_FILE} is corrupt at line {line}") from None
        out.append(clean)
    return tuple(out)


def measured_spread(scope: str = "all") -> Spread:
    """The measured spread of one EPA test: pooled CV per cycle and the City-Highway correlation.

    ``scope`` is ``"all"`` (MY2011-2023, the default the method uses) or ``"my2022"``.
    """
    rows = {(r["scope"], r["cycle"]): r for r in spread_table()}
    if (scope, "udds") not in rows or (scope, "hwfet") not in rows:
        have = sorted({r["scope"] for r in spread_table()})
        raise ParameterError(f"unknown spread scope {scope!r}; allowed: {', '.join(have)}")
    city, hwy = rows[(scope, "udds")], rows[(scope, "hwfet")]
    return Spread(
        city_pct=city["pooled_cv_pct"],
        highway_pct=hwy["pooled_cv_pct"],
        correlation=city["city_highway_correlation"],
        source=(
            f"EPA Test Car List repeats ({scope}): City {city['tests']} tests of {city['test_vehicles']} vehicles, "
            f"Highway {hwy['tests']} tests of {hwy['test_vehicles']} vehicles; pooled CV"
        ),
    )


def charge_efficiency_band(vehicle: Vehicle) -> tuple[float, float] | None:
    """Prior band of ``η_chrg`` for a vehicle whose charging efficiency is assumed, else None.

    Catalogue vehicles (ids ``epa-...``) have no measured ``η_chrg``: the band is docs/METHOD.md §4's
    85-92 % scaled by the vehicle's value over the default 0.88 (so exactly 85-92 % at the
    default, and the same relative band around a user's value), capped at 1. Thesis vehicles
    (usable over recharge energy, Eq. 3.23) and user vehicles keep theirs.
    """
    if not vehicle.vehicle_id.startswith(CATALOGUE_ID_PREFIX):
        return None
    low, high = PLAUSIBLE_CHARGE_EFFICIENCY
    scale = vehicle.charge_efficiency / DEFAULT_CHARGE_EFFICIENCY
    return (min(low * scale, 1.0), min(high * scale, 1.0))


def _check_level(level) -> float:
    low, high = LEVEL_LIMITS
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not math.isfinite(level):
        raise ParameterError(f"level must be a number, got {level!r}")
    if not low <= level <= high:
        raise ParameterError(
            f"level = {level:g} is out of range; allowed {low:g} to {high:g} (a fraction, not percent)"
        )
    return float(level)


def _check_samples(samples) -> int:
    low, high = SAMPLE_LIMITS
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not low <= samples <= high:
        raise ParameterError(f"samples = {samples!r} is out of range; allowed whole numbers {low:,} to {high:,}")
    return int(samples)


# ---- the engine --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class _Problem:
    """V vehicles' City/Highway sums and EPA targets; vehicles along the last axis."""

    sums: tuple  # CycleSums per fitted cycle, batch shape (V,)
    target_j: np.ndarray  # (2, V) EPA net battery energy per cycle at the vehicle's η
    tractive_kw: np.ndarray  # (2, V) net tractive power per cycle
    max_regen_w: np.ndarray  # (V,)
    eta_band: np.ndarray  # (V, 2): relative η factor band (1, 1 when η is known)
    extra_sums: tuple = ()  # CycleSums of extra measured cycles, batch shape (V,)
    extra_target_j: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))  # (n_extra, V)
    extra_sigma: float = 0.0  # log spread of one extra-cycle measurement
    #: (6, V) the reported fit's value of each of QUANTITIES: intervals are then the shortest containing it
    point: np.ndarray | None = None
    #: (6, V) values shown beside the fit that its intervals hold too (a fleet row's EPA net line)
    shown: np.ndarray | None = None


def _draw(problem: _Problem, n: int, spread: Spread, rng: np.random.Generator) -> dict:
    """``n`` posterior draws per vehicle: arrays of shape (n, V) and the weights (zero where rejected).

    ME, ``η`` and the log errors ``ε`` are drawn from their priors. Without a binding regen
    power limit, offset and accessory are linear in RF for fixed ME, so the RF values whose
    exact fit lands in the plausible box form one interval, found in closed form: RF is drawn
    uniformly inside it and the draw weighted by the interval's share of the RF range (the
    acceptance probability of a uniform RF, integrated out exactly). Vehicles whose regen limit
    binds somewhere in the RF range draw RF uniformly and keep the draws that land in the box.
    """
    v = problem.target_j.shape[1]
    (me_lo, me_hi), (rf_lo, rf_hi) = PLAUSIBLE_RANGES["marginal_efficiency"], PLAUSIBLE_RANGES["regen_fraction"]
    (o_lo, o_hi), (a_lo, a_hi) = PLAUSIBLE_RANGES["offset_w"], PLAUSIBLE_RANGES["accessory_w"]
    me = rng.uniform(me_lo, me_hi, (n, v))
    u = rng.random((n, v))
    z = rng.standard_normal((2, n, v))
    sd0, sd1, rho = spread.city_pct / 100.0, spread.highway_pct / 100.0, spread.correlation
    eps0, eps1 = sd0 * z[0], sd1 * (rho * z[0] + math.sqrt(1.0 - rho * rho) * z[1])  # Cholesky of the covariance
    band = problem.eta_band
    eta = band[:, 0] + (band[:, 1] - band[:, 0]) * rng.random((n, v))  # η over the vehicle's value
    s0, s1 = problem.sums
    pmax = problem.max_regen_w
    y0 = problem.target_j[0] * eta * np.exp(eps0)
    y1 = problem.target_j[1] * eta * np.exp(eps1)
    t0, t1, d0, d1 = s0.moving_s, s1.moving_s, s0.duration_s, s1.duration_s
    det = t0 * d1 - t1 * d0
    # Exact fit at RF = 0 plus RF times its slope: offset = o0 + RF·go, accessory = a0 + RF·ga,
    # with go = -ME·ko and ga = -ME·ka (ko, ka per vehicle).
    inv_me = 1.0 / me
    r0, r1 = y0 - s0.tractive_propel_j * inv_me, y1 - s1.tractive_propel_j * inv_me
    o0 = r0 * (d1 / det) - r1 * (d0 / det)
    a0 = r1 * (t0 / det) - r0 * (t1 / det)
    q0, q1 = s0.regen_active_brake_j, s1.regen_active_brake_j
    ko, ka = (q0 * d1 - q1 * d0) / det, (t0 * q1 - t1 * q0) / det
    low, high = rf_lo, rf_hi
    for c0, k, lo, hi in ((o0, ko, o_lo, o_hi), (a0, ka, a_lo, a_hi)):
        inv_g = inv_me * (-1.0 / np.where(k == 0.0, 1e-300, k))  # 1/slope; a zero slope gives ±huge bounds
        e1 = (lo - c0) * inv_g
        e2 = (hi - c0) * inv_g
        low = np.maximum(low, np.minimum(e1, e2))
        high = np.minimum(high, np.maximum(e1, e2))
    length = np.maximum(high - low, 0.0)
    linear = np.ones(v, dtype=bool)
    if np.any(np.isfinite(pmax)):
        for sums in problem.sums:
            linear &= ~(rf_hi * sums.regen_peak_w < -pmax)
    rf = np.where(linear, low + u * length, rf_lo + u * (rf_hi - rf_lo))
    if linear.all():
        rf_me = rf * me
        off, acc = o0 - rf_me * ko, a0 - rf_me * ka
        keep = length > 0
        share = length / (rf_hi - rf_lo)
    else:
        rhs0 = y0 - (s0.tractive_propel_j / me + me * s0.regen_j(rf, pmax))
        rhs1 = y1 - (s1.tractive_propel_j / me + me * s1.regen_j(rf, pmax))
        off, acc = (rhs0 * d1 - rhs1 * d0) / det, (t0 * rhs1 - t1 * rhs0) / det
        in_box = (off >= o_lo) & (off <= o_hi) & (acc >= a_lo) & (acc <= a_hi)
        keep = np.where(linear, length > 0, in_box)
        share = np.where(linear, length / (rf_hi - rf_lo), 1.0)
    # Jacobian weight E_City·E_Highway relative to the targets (≈ 1), times the RF share.
    weight = np.where(keep, share * (y0 / problem.target_j[0]) * (y1 / problem.target_j[1]), 0.0)
    for k, sums in enumerate(problem.extra_sums):
        pred = sums.battery_j(me, off, acc, rf, pmax)
        measured = problem.extra_target_j[k] * eta
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.log(np.where(keep, pred, 1.0) / measured) / problem.extra_sigma
        weight = weight * np.exp(-0.5 * z * z)
    x0, x1 = problem.tractive_kw
    b0 = y0 / (d0 * 1000.0)
    b1 = y1 / (d1 * 1000.0)
    slope = (b1 - b0) / (x1 - x0)
    return {
        "marginal_efficiency": me,
        "offset_w": off,
        "accessory_w": acc,
        "regen_fraction": rf,
        "marginal_efficiency_net": 1.0 / slope,
        "offset_net_kw": b0 - slope * x0,
        "charge_efficiency_factor": eta,
        "weight": weight,
    }


def _sorted_draws(values, weights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each vehicle's draws in order: values, weights and cumulative weights, (V, n) from (n, V) arrays.

    Draws of weight 0 (rejected) become +inf and sort last, so they take no part in a quantile or an interval;
    sorted along a contiguous axis (vehicles first), stable, so equal values keep their draw order.
    """
    wt = np.ascontiguousarray(np.asarray(weights, dtype=float).T)
    vt = np.where(wt > 0, np.asarray(values, dtype=float).T, np.inf)
    order = np.argsort(vt, axis=1, kind="stable")
    order += np.arange(vt.shape[0])[:, None] * vt.shape[1]  # flat indices: faster than take_along_axis
    w = np.take(wt, order)
    return np.take(vt, order), w, np.cumsum(w, axis=1)


def _quantiles_of(v: np.ndarray, cw: np.ndarray, qs: Sequence[float]) -> np.ndarray:
    """Weighted quantiles from :func:`_sorted_draws`: shape (len(qs), V); NaN where the weights sum to 0."""
    total = cw[:, -1]
    rows = np.arange(v.shape[0])
    out = np.empty((len(qs), v.shape[0]))
    for i, q in enumerate(qs):
        idx = np.minimum((cw < q * total[:, None]).sum(axis=1), v.shape[1] - 1)
        out[i] = v[rows, idx]
    out[:, total <= 0] = np.nan
    return out


def _weighted_quantiles(values: np.ndarray, weight: np.ndarray, qs: Sequence[float]) -> np.ndarray:
    """Weighted quantiles along axis 0 of (n, V) arrays: shape (len(qs), V); NaN where the weights sum to 0.

    The inverse of the weighted empirical distribution (the smallest value whose cumulative weight
    reaches ``q``).
    """
    v, _w, cw = _sorted_draws(values, weight)
    return _quantiles_of(v, cw, qs)


def interval_containing(values, weights, point: float, level: float) -> tuple[float, float]:
    """The shortest interval that holds at least ``level`` of the weighted draws and contains ``point``.

    Among the intervals from one draw to the draw where ``level`` of the weight is reached, each widened to
    reach ``point``, the narrowest (docs/METHOD.md "Uncertainty", "The fit and its interval"). A point inside
    the equal-tailed interval mostly gets an interval close to it; a point at a plausible bound gets one that
    reaches the bound; a point outside every draw (a fit outside the plausible ranges, where the prior puts no
    weight) gets one that reaches out to it. One vehicle's case of :func:`intervals_containing`.
    """
    v = np.asarray(values, dtype=float).reshape(-1, 1)
    w = np.asarray(weights, dtype=float).reshape(-1, 1)
    if not (w > 0).any():
        raise ValueError("interval_containing needs at least one draw of positive weight")
    low, high = intervals_containing(v, w, np.array([float(point)]), level)
    return float(low[0]), float(high[0])


def intervals_containing(values, weights, points, level: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`interval_containing` for V vehicles at once: draws and weights (n, V), points (V,).

    ``points`` may also be (k, V): each interval then contains all k values of its vehicle. Returns ``(low,
    high)``, each (V,); NaN for a vehicle whose weights sum to 0. Draws of weight 0 (rejected) take no part, so a
    vehicle's interval is the same whether its rejected draws are passed or left out.
    """
    return _shortest_of(*_sorted_draws(values, weights), points, level)


def _shortest_of(v: np.ndarray, w: np.ndarray, cw: np.ndarray, points, level: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`intervals_containing` from :func:`_sorted_draws`."""
    n_v, n = v.shape
    p = np.asarray(points, dtype=float).reshape(-1, n_v)
    p_low, p_high = p.min(axis=0), p.max(axis=0)
    total = cw[:, -1]
    before = cw - w  # weight below each draw
    # For each start i: the first j with weight from i to j at least level·total.
    target = before + level * total[:, None] * (1.0 - 1e-12)
    j = np.stack([np.searchsorted(cw[k], target[k], side="left") for k in range(n_v)]) if n_v else target
    ok = (j < n) & np.isfinite(v)
    flat = np.minimum(j, n - 1).astype(int) + np.arange(n_v)[:, None] * n
    low = np.minimum(v, p_low[:, None])
    high = np.maximum(np.take(v, flat), p_high[:, None])
    k = np.argmin(np.where(ok, high - low, np.inf), axis=1)
    rows = np.arange(n_v)
    out_low, out_high = low[rows, k], high[rows, k]
    dead = total <= 0
    out_low[dead] = np.nan
    out_high[dead] = np.nan
    return out_low, out_high


def _compact(draws: dict) -> dict:
    """Move each vehicle's kept draws to the top rows and drop the rows no vehicle uses (weights 0 pad)."""
    keep = draws["weight"] > 0
    m = max(int(keep.sum(axis=0).max()), 1)
    if m == keep.shape[0]:
        return draws
    order = np.argsort(~keep, axis=0, kind="stable")[:m]  # kept rows first, in draw order
    flat = order * keep.shape[1] + np.arange(keep.shape[1])  # flat indices into the C-ordered (n, V) arrays
    return {k: np.take(np.ascontiguousarray(a), flat) for k, a in draws.items()}


def _summaries(draws: dict, level: float, point: np.ndarray | None = None, shown: np.ndarray | None = None) -> dict:
    """Per vehicle: kept count, effective sample size, intervals, medians and the correlation matrix.

    Intervals are equal-tailed, or with ``point`` ((6, V), the fit's values) the shortest containing the point
    (:func:`intervals_containing`), holding ``shown`` ((6, V)) too when given.
    """
    draws = _compact(draws)
    w = draws["weight"]
    total = w.sum(axis=0)
    ess = np.where(total > 0, total**2 / np.maximum((w * w).sum(axis=0), 1e-300), 0.0)
    qs = (0.5 * (1.0 - level), 0.5, 0.5 * (1.0 + level))
    stack = np.stack([draws[q] for q in QUANTITIES])  # (6, n, V)
    quant = np.empty((len(QUANTITIES), 3, w.shape[1]))
    for i, x in enumerate(stack):
        v, ws, cw = _sorted_draws(x, w)  # sorted once for the median and the interval
        quant[i] = _quantiles_of(v, cw, qs)
        if point is not None:
            held = point[i] if shown is None else np.stack([point[i], shown[i]])
            quant[i, 0], quant[i, 2] = _shortest_of(v, ws, cw, held, level)
    with np.errstate(invalid="ignore", divide="ignore"):
        wn = w / total
        mean = np.einsum("qnv,nv->qv", stack, wn)
        dev = stack - mean[:, None, :]
        cov = np.einsum("inv,jnv,nv->vij", dev, dev, wn)
        sd = np.sqrt(np.einsum("vii->vi", cov))
        corr = cov / (sd[:, :, None] * sd[:, None, :])
    out = {} if point is None else {"point": np.asarray(point, dtype=float)}  # the values the intervals contain
    return out | {
        "accepted": (w > 0).sum(axis=0),
        "ess": ess,
        "low": quant[:, 0],
        "median": quant[:, 1],
        "high": quant[:, 2],
        "mean": mean,
        "correlation": corr,
    }


def _run_blocks(problem_for, indices: np.ndarray, n: int, spread: Spread, rng, level: float, keep_draws: bool):
    """Draw and summarise vehicles in blocks (bounds memory); ``problem_for(indices)`` builds a block's problem."""
    per_block = max(1, _BLOCK_ELEMENTS // n)
    parts, kept = [], None
    for start in range(0, len(indices), per_block):
        problem = problem_for(indices[start : start + per_block])
        draws = _draw(problem, n, spread, rng)
        parts.append(_summaries(draws, level, problem.point, problem.shown))
        if keep_draws:
            kept = draws
    merged = {k: np.concatenate([p[k] for p in parts], axis=-1 if k != "correlation" else 0) for k in parts[0]}
    return merged, kept


#: A vehicle with some but fewer than MIN_ACCEPTED kept draws is drawn again with this many times the draws.
REFINE_FACTOR = 10


def _run(problem_for, n_vehicles: int, n: int, spread: Spread, seed: int, level: float, keep_draws: bool):
    """:func:`_run_blocks` over every vehicle, then again with more draws for the thinly identified ones.

    Returns the summary, the kept draws (one vehicle only) and the draws used per vehicle.
    """
    rng = np.random.default_rng(seed)
    summary, draws = _run_blocks(problem_for, np.arange(n_vehicles), n, spread, rng, level, keep_draws)
    used = np.full(n_vehicles, n)
    acc = summary["accepted"]
    thin = np.flatnonzero((acc > 0) & (acc < MIN_ACCEPTED))
    n_more = min(n * REFINE_FACTOR, SAMPLE_LIMITS[1])
    if thin.size and n_more > n:
        more, more_draws = _run_blocks(problem_for, thin, n_more, spread, rng, level, keep_draws)
        for key, value in more.items():
            if key == "correlation":
                summary[key][thin] = value
            else:
                summary[key][..., thin] = value
        used[thin] = n_more
        if keep_draws:
            draws = more_draws
    return summary, draws, used


# ---- one vehicle -------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class ParameterUncertainty:
    """Posterior intervals of the tuned parameters of one vehicle (see the module doc).

    ``intervals`` maps each of :data:`QUANTITIES` to ``(low, high)`` at ``level``, or None when fewer
    than :data:`MIN_ACCEPTED` draws were kept (no plausible exact fit within the spread). Without a
    ``point`` they are equal-tailed; with one (the fit they are reported with, ``point``: each quantity's
    value) each is the shortest interval at ``level`` that contains the point's value
    (:func:`interval_containing`). ``correlation`` is the weighted correlation matrix in :data:`QUANTITIES` order.
    ``draws`` holds the kept draws (and ``weights``) for plots.
    """

    vehicle: Vehicle
    base: PowertrainParams
    grade_pct: float
    level: float
    cycles: tuple[str, ...]
    extra_cycles: tuple[str, ...]
    spread: Spread
    extra_spread_pct: float | None
    charge_efficiency_band: tuple[float, float] | None
    samples: int
    seed: int
    accepted: int
    effective_samples: float
    intervals: dict
    medians: dict
    correlation: np.ndarray
    draws: dict
    weights: np.ndarray
    point: dict | None = None

    def __post_init__(self):
        for arr in (self.correlation, self.weights, *self.draws.values()):
            arr.setflags(write=False)

    @property
    def identified(self) -> bool:
        """True when enough draws were kept to report intervals."""
        return self.accepted >= MIN_ACCEPTED

    @property
    def acceptance(self) -> float:
        """Share of draws kept (offset and accessory in their plausible ranges)."""
        return self.accepted / self.samples

    def width(self, name: str) -> float | None:
        """Interval width of one quantity (None when not identified)."""
        rng = self.intervals[name]
        return None if rng is None else rng[1] - rng[0]

    def correlation_dict(self) -> dict | None:
        """``{name: {name: r}}`` (None when not identified)."""
        if not self.identified:
            return None
        return {
            a: {b: float(self.correlation[i, j]) for j, b in enumerate(QUANTITIES)} for i, a in enumerate(QUANTITIES)
        }

    def params_at(self, index: int) -> PowertrainParams:
        """The parameter set of one kept draw (cutoff and regen limit from ``base``)."""
        return replace(self.base, **{n: float(self.draws[n][index]) for n in _FITTED})

    def open_share(self) -> dict:
        """Per tuned parameter: the interval's width over its plausible range's (1: the data leave it free; None if not identified)."""
        out = {}
        for name in _FITTED:
            lo, hi = PLAUSIBLE_RANGES[name]
            width = self.width(name)
            out[name] = None if width is None else width / (hi - lo)
        return out

    def net_line_band(self, tractive_kw) -> dict:
        """The posterior of the net Willans line at tractive powers ``tractive_kw`` [kW]: low, median, high [kW].

        Each kept draw is an exact fit to its perturbed EPA points, so its net line is
        ``P_bat = P_TR/ME_net + offset_net``; the band is the weighted quantiles at each power.
        """
        if not self.identified:
            raise FitError(f"{self.vehicle.name}: too few plausible exact fits within the spread for a band")
        x = np.atleast_1d(np.asarray(tractive_kw, dtype=float))
        lines = x[None, :] / self.draws["marginal_efficiency_net"][:, None] + self.draws["offset_net_kw"][:, None]
        w = np.broadcast_to(self.weights[:, None], lines.shape)
        low, median, high = _weighted_quantiles(lines, w, (0.5 * (1 - self.level), 0.5, 0.5 * (1 + self.level)))
        return {"tractive_kw": x, "low_kw": low, "median_kw": median, "high_kw": high}

    def measurement_factor(self, cycle_id: str) -> tuple[float, float]:
        """``(low, high)`` factors on a measured value holding one test's spread at ``level`` (City's off HWFET)."""
        pct = self.spread.highway_pct if cycle_id == "hwfet" else self.spread.city_pct
        z = statistics.NormalDist().inv_cdf(0.5 * (1.0 + self.level))
        return (math.exp(-z * pct / 100.0), math.exp(z * pct / 100.0))

    def to_dict(self) -> dict:
        """JSON-ready summary (no draws)."""
        return {
            "vehicle": self.vehicle.vehicle_id,
            "level": self.level,
            "cycles": list(self.cycles),
            "extra_cycles": list(self.extra_cycles),
            "spread_pct": {"udds": self.spread.city_pct, "hwfet": self.spread.highway_pct},
            "spread_correlation": self.spread.correlation,
            "spread_source": self.spread.source,
            "extra_spread_pct": self.extra_spread_pct,
            "charge_efficiency_band": None
            if self.charge_efficiency_band is None
            else list(self.charge_efficiency_band),
            "samples": self.samples,
            "seed": self.seed,
            "accepted": self.accepted,
            "effective_samples": self.effective_samples,
            "identified": self.identified,
            "intervals": {k: (None if v is None else [v[0], v[1]]) for k, v in self.intervals.items()},
            "interval_kind": "equal-tailed" if self.point is None else "shortest containing the fit",
            "point": None if self.point is None else dict(self.point),
            "medians": dict(self.medians),
            "correlation": self.correlation_dict(),
        }


def fit_uncertainty(
    vehicle: Vehicle,
    *,
    level: float = DEFAULT_LEVEL,
    spread: Spread | None = None,
    extra_cycles: Sequence[str] = (),
    extra_spread_pct: float | None = None,
    charge_efficiency_band: tuple[float, float] | None | str = "auto",
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    base: PowertrainParams | None = None,
    grade_pct: float = 0.0,
    point: PowertrainParams | None = None,
) -> ParameterUncertainty:
    """Posterior intervals of ME, offset, accessory, RF, ME_net and offset_net for one vehicle.

    Parameters
    ----------
    vehicle : Vehicle
        Needs EPA City and Highway energy (and a measurement on every ``extra_cycles``).
    level : float
        Interval level, a fraction (default 0.9): equal-tailed weighted quantiles, or with ``point`` the
        shortest interval containing it.
    spread : Spread, optional
        Test-to-test spread; defaults to :func:`measured_spread`.
    extra_cycles : sequence of str
        Further measured cycles (e.g. ``("us06",)`` for the Model X) whose likelihood narrows
        the posterior (the three-point case).
    extra_spread_pct : float, optional
        Spread of one extra-cycle measurement [%]; defaults to the City spread (the larger; the
        Test Car List holds no repeated US06 tests).
    charge_efficiency_band : (low, high), None or "auto"
        Prior band of ``η_chrg`` (uniform); "auto" is :func:`charge_efficiency_band`.
    samples, seed : int
        Monte Carlo draws and the seed (the result is deterministic given both). A vehicle with
        some but fewer than :data:`MIN_ACCEPTED` kept draws is drawn again with
        :data:`REFINE_FACTOR` times as many (``samples`` of the result says how many were used).
    base : PowertrainParams, optional
        Supplies cutoff and regen power limit; defaults to the vehicle's preset.
    grade_pct : float
        Road grade [%] (rise over run × 100) on every step; 0 is the flat road EPA's tests use.
    point : PowertrainParams, optional
        The fit the intervals are reported with (Auto-fit's result): each interval is then the shortest at
        ``level`` that contains the point's value of its quantity (the point's ME_net and offset_net are
        those of its model net line), so a reported fit always lies inside its interval. Without it the
        intervals are equal-tailed.

    Returns
    -------
    ParameterUncertainty
        The intervals and medians of :data:`QUANTITIES`, their correlation, the kept draws and
        their weights, and how many draws were kept of how many.
    """
    level = _check_level(level)
    if point is not None and not isinstance(point, PowertrainParams):
        raise ParameterError(f"point must be a PowertrainParams (the fit), got {type(point).__name__}")
    samples = _check_samples(samples)
    spread = measured_spread() if spread is None else spread
    base = vehicle.preset if base is None else base
    band = charge_efficiency_band_for(vehicle, charge_efficiency_band)
    extra = tuple(extra_cycles)
    for c in extra:
        if c in CITY_HIGHWAY:
            raise FitError(f"extra cycle {c!r} is already fitted; give cycles beyond {', '.join(CITY_HIGHWAY)}")
    if extra_spread_pct is None:
        extra_spread_pct = spread.city_pct
    if extra and not (0.0 < extra_spread_pct <= SPREAD_LIMITS_PCT[1]):
        raise ParameterError(f"extra_spread_pct = {extra_spread_pct!r} is out of range; allowed above 0 to 20 %")
    for c in (*CITY_HIGHWAY, *extra):
        require_epa_dc_wh_per_mi(vehicle, c)  # a clear error before any work
    arrays = vehicle_arrays([vehicle])
    cutoff = np.array([base.cutoff_mps])

    def batch_sums(cycle_id: str):
        return cycle_sums(load_cycle(cycle_id), **arrays, cutoff_mps=cutoff, grade_pct=grade_pct)

    sums = tuple(batch_sums(c) for c in CITY_HIGHWAY)
    eta0 = vehicle.charge_efficiency
    rel = np.array([[1.0, 1.0]]) if band is None else np.array([[band[0] / eta0, band[1] / eta0]])
    point_values = None
    if point is not None:
        from .netline import model_net_line  # the point's own net line: its ME_net and offset_net

        line = model_net_line(vehicle, point, grade_pct=grade_pct)
        point_values = {
            **{n: float(getattr(point, n)) for n in _FITTED},
            "marginal_efficiency_net": float(line.marginal_efficiency_net),
            "offset_net_kw": float(line.offset_net_kw),
        }
    problem = _Problem(
        sums=sums,
        target_j=np.array([[_target_j(vehicle, c)] for c in CITY_HIGHWAY]),
        tractive_kw=np.stack([s.tractive_kw for s in sums]),
        max_regen_w=np.array([base.max_regen_w]),
        eta_band=rel,
        extra_sums=tuple(batch_sums(c) for c in extra),
        extra_target_j=np.array([[_target_j(vehicle, c)] for c in extra]).reshape(len(extra), 1),
        extra_sigma=extra_spread_pct / 100.0,
        point=None if point_values is None else np.array([[point_values[q]] for q in QUANTITIES]),
    )
    summary, draws, used = _run(lambda _indices: problem, 1, samples, spread, seed, level, keep_draws=True)
    keep = draws["weight"][:, 0] > 0
    accepted = int(summary["accepted"][0])
    identified = accepted >= MIN_ACCEPTED
    intervals = {
        q: ((float(summary["low"][i, 0]), float(summary["high"][i, 0])) if identified else None)
        for i, q in enumerate(QUANTITIES)
    }
    medians = {q: (float(summary["median"][i, 0]) if identified else None) for i, q in enumerate(QUANTITIES)}
    kept_draws = {q: np.ascontiguousarray(draws[q][keep, 0]) for q in (*QUANTITIES, "charge_efficiency_factor")}
    weights = np.ascontiguousarray(draws["weight"][keep, 0])
    return ParameterUncertainty(
        vehicle=vehicle,
        base=base,
        grade_pct=grade_pct,
        level=level,
        cycles=CITY_HIGHWAY,
        extra_cycles=extra,
        spread=spread,
        extra_spread_pct=float(extra_spread_pct) if extra else None,
        charge_efficiency_band=band,
        samples=int(used[0]),
        seed=seed,
        accepted=accepted,
        effective_samples=float(summary["ess"][0]),
        intervals=intervals,
        medians=medians,
        correlation=np.array(summary["correlation"][0]),
        draws=kept_draws,
        weights=weights,
        point=point_values,
    )


def charge_efficiency_band_for(vehicle: Vehicle, band) -> tuple[float, float] | None:
    """Resolve a ``charge_efficiency_band`` argument ("auto", None or (low, high)) for a vehicle."""
    if isinstance(band, str):
        if band != "auto":
            raise ParameterError(f"charge_efficiency_band {band!r} is not allowed; give 'auto', None or (low, high)")
        return charge_efficiency_band(vehicle)
    if band is None:
        return None
    try:
        low, high = (float(x) for x in band)
    except (TypeError, ValueError):
        raise ParameterError(f"charge_efficiency_band {band!r} must be (low, high) fractions") from None
    if not (0.5 <= low <= vehicle.charge_efficiency <= high <= 1.0):
        raise ParameterError(
            f"charge_efficiency_band ({low:g}, {high:g}) must hold the vehicle's {vehicle.charge_efficiency:g} "
            "within 0.5 to 1 (fractions)"
        )
    return (low, high)


def _target_j(vehicle: Vehicle, cycle_id: str) -> float:
    """EPA net battery energy on a cycle [J] at the vehicle's charging efficiency."""
    cycle = load_cycle(cycle_id)
    return require_epa_dc_wh_per_mi(vehicle, cycle_id) * cycle.distance_mi * J_PER_WH


# ---- predictions -------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class PredictionInterval:
    """Predicted DC energy per mile on a cycle [Wh/mi] with its intervals at ``level``.

    ``interval`` is the model's (parameter uncertainty only); ``measurement_interval`` adds one
    test's spread (``measurement_spread_pct``), the interval a single new measurement should
    fall in. ``measured_wh_per_mi`` is the vehicle's measured value where there is one.
    """

    vehicle: str
    cycle: str
    level: float
    median_wh_per_mi: float
    interval: tuple[float, float]
    measurement_interval: tuple[float, float]
    measurement_spread_pct: float
    measured_wh_per_mi: float | None

    @property
    def measured_within(self) -> bool | None:
        """Whether the measured value lies in the measurement interval (None without one)."""
        if self.measured_wh_per_mi is None:
            return None
        low, high = self.measurement_interval
        return bool(low <= self.measured_wh_per_mi <= high)

    def as_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "vehicle": self.vehicle,
            "cycle": self.cycle,
            "level": self.level,
            "median_wh_per_mi": self.median_wh_per_mi,
            "interval_wh_per_mi": list(self.interval),
            "measurement_interval_wh_per_mi": list(self.measurement_interval),
            "measurement_spread_pct": self.measurement_spread_pct,
            "measured_wh_per_mi": self.measured_wh_per_mi,
            "measured_within": self.measured_within,
        }


def predict_interval(
    result: ParameterUncertainty,
    cycle: Cycle | str,
    *,
    level: float | None = None,
    measurement_spread_pct: float | None = None,
) -> PredictionInterval:
    """Propagate the posterior draws to the DC energy per mile on any cycle.

    Parameters
    ----------
    result : ParameterUncertainty
        From :func:`fit_uncertainty` (must be identified).
    cycle : Cycle or str
        A built-in cycle id or a loaded (e.g. uploaded) cycle.
    level : float, optional
        Defaults to the result's level.
    measurement_spread_pct : float, optional
        Spread of one test on this cycle [%]; defaults to the Highway spread on HWFET and the
        City spread elsewhere (the larger; no other cycle has repeats in the data).
    """
    if not result.identified:
        raise FitError(
            f"{result.vehicle.name} has too few plausible exact fits within the spread ({result.accepted} kept draws, "
            f"at least {MIN_ACCEPTED} needed) for a prediction interval"
        )
    level = result.level if level is None else _check_level(level)
    cycle = load_cycle(cycle) if isinstance(cycle, str) else cycle
    if cycle.distance_m <= 0:
        raise ParameterError(f"cycle {cycle.name!r} covers no distance, so energy per mile is undefined")
    if measurement_spread_pct is None:
        measurement_spread_pct = result.spread.highway_pct if cycle.cycle_id == "hwfet" else result.spread.city_pct
    low, high = SPREAD_LIMITS_PCT
    if not low <= measurement_spread_pct <= high:
        raise ParameterError(f"measurement_spread_pct = {measurement_spread_pct:g} is out of range; allowed 0 to 20 %")
    sums = vehicle_cycle_sums(result.vehicle, cycle, cutoff_mps=result.base.cutoff_mps, grade_pct=result.grade_pct)
    d = result.draws
    energy_j = sums.battery_j(
        d["marginal_efficiency"], d["offset_w"], d["accessory_w"], d["regen_fraction"], result.base.max_regen_w
    )
    wh_per_mi = energy_j / J_PER_WH / cycle.distance_mi
    rng = np.random.default_rng([result.seed, 1])
    noisy = wh_per_mi * np.exp(measurement_spread_pct / 100.0 * rng.standard_normal(wh_per_mi.shape))
    qs = (0.5 * (1.0 - level), 0.5, 0.5 * (1.0 + level))
    w = result.weights[:, None]
    model = _weighted_quantiles(wh_per_mi[:, None], w, qs)[:, 0]
    meas = _weighted_quantiles(noisy[:, None], w, qs)[:, 0]
    measured = epa_dc_wh_per_mi(result.vehicle, cycle.cycle_id) if cycle.built_in and result.grade_pct == 0 else None
    return PredictionInterval(
        vehicle=result.vehicle.vehicle_id,
        cycle=cycle.cycle_id,
        level=level,
        median_wh_per_mi=float(model[1]),
        interval=(float(model[0]), float(model[2])),
        measurement_interval=(float(meas[0]), float(meas[2])),
        measurement_spread_pct=float(measurement_spread_pct),
        measured_wh_per_mi=measured,
    )


# ---- the three-point case ----------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class ThreePointComparison:
    """Intervals from City + Highway, and with a third measured cycle; ``narrowing`` is width3/width2 per quantity."""

    two_point: ParameterUncertainty
    three_point: ParameterUncertainty

    @property
    def narrowing(self) -> dict:
        """Per quantity, the three-point interval's width over the two-point one (None where either has none)."""
        out = {}
        for q in QUANTITIES:
            w2, w3 = self.two_point.width(q), self.three_point.width(q)
            out[q] = None if w2 is None or w3 is None or w2 == 0 else w3 / w2
        return out

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "extra_cycles": list(self.three_point.extra_cycles),
            "two_point": self.two_point.to_dict(),
            "three_point": self.three_point.to_dict(),
            "width_ratio": self.narrowing,
        }


def three_point_comparison(vehicle: Vehicle, extra_cycle: str = "us06", **kwargs) -> ThreePointComparison | None:
    """How much a third measured cycle narrows each interval; None when the vehicle has no measurement on it."""
    if epa_dc_wh_per_mi(vehicle, extra_cycle) is None:
        return None
    two = fit_uncertainty(vehicle, **kwargs)
    three = fit_uncertainty(vehicle, extra_cycles=(extra_cycle,), **kwargs)
    return ThreePointComparison(two_point=two, three_point=three)


# ---- a fleet -----------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetUncertainty:
    """Intervals of many vehicles (axis 0 follows ``vehicles``); arrays (V, 6) in :data:`QUANTITIES` order.

    Without ``point`` the intervals are equal-tailed; with it (the fits they are reported with, (V, 6)) each is
    the shortest at ``level`` that contains the fit's value, as :func:`fit_uncertainty` with ``point``.
    """

    vehicles: tuple[Vehicle, ...]
    level: float
    spread: Spread
    samples: int
    seed: int
    samples_used: np.ndarray
    accepted: np.ndarray
    low: np.ndarray
    median: np.ndarray
    high: np.ndarray
    point: np.ndarray | None = None

    def __post_init__(self):
        for arr in (self.samples_used, self.accepted, self.low, self.median, self.high, self.point):
            if arr is not None:
                arr.setflags(write=False)

    @property
    def interval_kind(self) -> str:
        """How the intervals were chosen (the JSON's ``interval_kind``, as :meth:`ParameterUncertainty.to_dict`)."""
        return "equal-tailed" if self.point is None else "shortest containing the fit"

    @property
    def identified(self) -> np.ndarray:
        """Per vehicle, whether enough draws were kept for intervals (:data:`MIN_ACCEPTED`)."""
        return self.accepted >= MIN_ACCEPTED

    def rows(self) -> list[dict]:
        """One JSON-ready dict per vehicle: id, name, kept draws, ``interval_kind``, intervals.

        ``<quantity>_low/_median/_high`` (None if not identified); with fits also ``<quantity>_point`` (the fit's value).
        """
        parts = [("low", self.low), ("median", self.median), ("high", self.high)]
        if self.point is not None:
            parts.append(("point", self.point))
        out = []
        for i, v in enumerate(self.vehicles):
            ok = bool(self.identified[i])
            row = {
                "vehicle_id": v.vehicle_id,
                "name": v.name,
                "accepted": int(self.accepted[i]),
                "identified": ok,
                "interval_kind": self.interval_kind,
            }
            for j, q in enumerate(QUANTITIES):
                for part, arr in parts:
                    row[f"{q}_{part}"] = float(arr[i, j]) if ok or part == "point" else None
            out.append(row)
        return out


def fleet_uncertainty(
    vehicles: Sequence[Vehicle],
    *,
    level: float = DEFAULT_LEVEL,
    spread: Spread | None = None,
    charge_efficiency_band: tuple[float, float] | None | str = "auto",
    samples: int = FLEET_SAMPLES,
    seed: int = 0,
    fits: FleetResults | None = None,
) -> FleetUncertainty:
    """:func:`fit_uncertainty` (City + Highway) for many vehicles at once, vectorised over vehicles and draws.

    ``fits``: the fleet fit the intervals are reported with (:func:`willans_core.fleet.fleet_results` of the same
    vehicles): each interval is then the shortest at ``level`` containing the fit's value (the rule of
    :func:`fit_uncertainty` with ``point``, through the same :func:`intervals_containing`), ME_net and offset_net
    those of the fit's model net line; the intervals of ME_net and offset_net also hold the EPA net line the
    fleet's rows show (the same line, to rounding, where the fit is exact). Without fits they are equal-tailed.
    """
    level = _check_level(level)
    samples = _check_samples(samples)
    spread = measured_spread() if spread is None else spread
    vehicles = tuple(vehicles)
    n_v = len(vehicles)
    tuned = None if fits is None else _fleet_points(vehicles, fits)
    if n_v == 0:
        empty = np.empty((0, len(QUANTITIES)))
        return FleetUncertainty(
            vehicles=(),
            level=level,
            spread=spread,
            samples=samples,
            seed=seed,
            samples_used=np.zeros(0, dtype=int),
            accepted=np.zeros(0, dtype=int),
            low=empty,
            median=empty.copy(),
            high=empty.copy(),
            point=None if fits is None else empty.copy(),
        )
    for v in vehicles:
        for c in CITY_HIGHWAY:
            require_epa_dc_wh_per_mi(v, c)
    cycles = [load_cycle(c) for c in CITY_HIGHWAY]
    arrays = vehicle_arrays(vehicles)
    cutoff = np.array([v.preset.cutoff_mps for v in vehicles])
    max_regen = np.array([v.preset.max_regen_w for v in vehicles])
    eta = np.array([v.charge_efficiency for v in vehicles])
    mpge = np.array([[v.mpge(c) for v in vehicles] for c in CITY_HIGHWAY])  # (2, V)
    target = WH_PER_GALLON_EQUIVALENT / mpge * eta * np.array([[c.distance_mi] for c in cycles]) * J_PER_WH
    rel = np.ones((n_v, 2))
    for i, v in enumerate(vehicles):
        band = charge_efficiency_band_for(v, charge_efficiency_band)
        if band is not None:
            rel[i] = (band[0] / v.charge_efficiency, band[1] / v.charge_efficiency)

    if fits is not None:
        epa_line = np.stack([fits.marginal_efficiency_net, fits.offset_net_kw])  # as the fleet's rows show it

    def problem_for(block: np.ndarray) -> _Problem:
        sub = {k: a[block] for k, a in arrays.items()}
        sums = tuple(cycle_sums(c, **sub, cutoff_mps=cutoff[block]) for c in cycles)
        tractive_kw = np.stack([s.tractive_kw for s in sums])
        point = shown = None
        if tuned is not None:
            fit = tuned[:, block]
            me, off, acc, rf = fit
            battery_kw = np.stack([s.battery_kw(me, off, acc, rf, max_regen[block]) for s in sums])  # model points
            slope, offset_net = line_through(tractive_kw.T, battery_kw.T)  # its model net line
            point = np.concatenate([fit, [1.0 / slope, offset_net]])
            shown = np.concatenate([fit, epa_line[:, block]])
        return _Problem(
            sums=sums,
            target_j=target[:, block],
            tractive_kw=tractive_kw,
            max_regen_w=max_regen[block],
            eta_band=rel[block],
            point=point,
            shown=shown,
        )

    summary, _, used = _run(problem_for, n_v, samples, spread, seed, level, keep_draws=False)
    point_values = None if tuned is None else np.ascontiguousarray(summary["point"].T)
    return FleetUncertainty(
        vehicles=vehicles,
        level=level,
        spread=spread,
        samples=samples,
        seed=seed,
        samples_used=used,
        accepted=np.asarray(summary["accepted"]),
        low=np.ascontiguousarray(summary["low"].T),
        median=np.ascontiguousarray(summary["median"].T),
        high=np.ascontiguousarray(summary["high"].T),
        point=point_values,
    )


def _fleet_points(vehicles: tuple[Vehicle, ...], fits: FleetResults) -> np.ndarray:
    """The fits' tuned values, (4, V) in :data:`TUNED_PARAMETERS` order, checked to be of ``vehicles``."""
    if [v.vehicle_id for v in fits.vehicles] != [v.vehicle_id for v in vehicles]:
        raise ParameterError("fits must be the fleet fit of the same vehicles, in the same order")
    return np.stack([np.asarray(getattr(fits, n), dtype=float) for n in _FITTED]).reshape(len(_FITTED), len(vehicles))
