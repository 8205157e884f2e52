"""Tuning the four powertrain parameters to EPA data (MODEL.md §5).

For fixed ME and RF, cycle-average battery power is linear in offset and
accessory load, so every (ME, RF) has exactly one (offset, accessory) that
hits both EPA points: a 2×2 solve. The set of exact fits is a surface over
(ME, RF) (:func:`exact_fit_family`); :func:`autofit` picks one of them by a
stated rule, or the best least-squares fit where no exact one exists.

Selection rule of :func:`autofit` (the thesis's convention made explicit):

1. Search the plausible ranges (ME 86-98 %, offset 0-1000 W, accessory
   300-850 W, RF 75-95 %). Among exact fits (every residual below
   ``EXACT_TOLERANCE_PCT``) take the RF closest to 94 % (the thesis's value,
   lowered only when the data need less), then the fit closest to the middle
   of the plausible ranges (normalised squared distance).
2. If no exact fit is plausible, search the hard limits and return the fit
   with the smallest residual, closest to the plausible ranges; the result
   names the parameters outside their plausible range (``binding_bounds``).
3. With three or more cycles, fit by least squares inside the plausible
   ranges, falling back to the hard limits when that is far better.

Any of the four parameters can be locked; the others are fitted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .cycles import load_cycle
from .epa import battery_kw_cycle_avg, require_epa_dc_wh_per_mi
from .errors import FitError, ParameterError
from .netline import CITY_HIGHWAY
from .powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, TUNED_PARAMETERS, PowertrainParams
from .simulation import CycleSums, vehicle_cycle_sums
from .vehicles import Vehicle

#: Residual below which a fit counts as exact [%].
EXACT_TOLERANCE_PCT = 0.01
#: Regen fraction the thesis uses unless the data need less (Table 4.6).
PREFERRED_REGEN_FRACTION = 0.94
#: Grid steps of the search.
ME_STEP = 0.0005
RF_STEP = 0.005


@dataclass(frozen=True, kw_only=True)
class FamilyRanges:
    """Range of each parameter across the plausible exact fits (None if empty)."""

    count: int
    total: int
    ranges: dict

    def as_dict(self) -> dict:
        return {"plausible_count": self.count, "grid_points": self.total, **self.ranges}


@dataclass(frozen=True, kw_only=True)
class FitResult:
    """Outcome of :func:`autofit`."""

    params: PowertrainParams
    cycles: tuple[str, ...]
    residual_pct: dict
    plausible: bool
    exact: bool
    binding_bounds: tuple[str, ...]
    locked: tuple[str, ...]
    family: FamilyRanges | None
    message: str

    def as_dict(self) -> dict:
        from .simulation import params_to_public

        return {
            "params": params_to_public(self.params),
            "cycles": list(self.cycles),
            "residual_pct": self.residual_pct,
            "plausible": self.plausible,
            "exact": self.exact,
            "binding_bounds": list(self.binding_bounds),
            "locked": list(self.locked),
            "family": None if self.family is None else self.family.as_dict(),
            "message": self.message,
        }


@dataclass(frozen=True, kw_only=True)
class FitFamily:
    """Exact fits over a (ME, RF) grid: axis 0 is ME, axis 1 is RF."""

    marginal_efficiency: np.ndarray  # (n_me,)
    regen_fraction: np.ndarray  # (n_rf,)
    offset_w: np.ndarray  # (n_me, n_rf)
    accessory_w: np.ndarray  # (n_me, n_rf)
    plausible: np.ndarray  # (n_me, n_rf) bool

    def __post_init__(self):
        for name in ("marginal_efficiency", "regen_fraction", "offset_w", "accessory_w", "plausible"):
            getattr(self, name).setflags(write=False)

    def ranges(self) -> FamilyRanges:
        """Range of each parameter across the plausible exact fits."""
        me, rf = np.meshgrid(self.marginal_efficiency, self.regen_fraction, indexing="ij")
        mask = self.plausible
        values = {
            "marginal_efficiency": me,
            "offset_w": self.offset_w,
            "accessory_w": self.accessory_w,
            "regen_fraction": rf,
        }
        ranges = {
            name: (None if not mask.any() else [float(arr[mask].min()), float(arr[mask].max())])
            for name, arr in values.items()
        }
        return FamilyRanges(count=int(mask.sum()), total=int(mask.size), ranges=ranges)


class _Problem:
    """Per-cycle sums and EPA targets of one vehicle."""

    def __init__(self, vehicle: Vehicle, cycles: Sequence[str], base: PowertrainParams, grade_pct: float):
        if len(cycles) < 2:
            raise FitError(f"a fit needs at least 2 cycles with EPA data, got {list(cycles)}")
        self.cycles = tuple(cycles)
        self.base = base
        sums: list[CycleSums] = []
        targets = []
        for cycle_id in cycles:
            cycle = load_cycle(cycle_id)
            wh = require_epa_dc_wh_per_mi(vehicle, cycle_id)
            targets.append(battery_kw_cycle_avg(wh, cycle) * 1000.0 * cycle.duration_s)
            sums.append(vehicle_cycle_sums(vehicle, cycle, cutoff_mps=base.cutoff_mps, grade_pct=grade_pct))
        self.sums = sums
        self.target_j = np.array(targets)
        self.moving_s = np.array([s.moving_s for s in sums])
        self.duration_s = np.array([s.duration_s for s in sums])
        self.propel_j = np.array([float(s.tractive_propel_j) for s in sums])

    def nonlinear_part_j(self, me, rf):
        """``E_TR+/ME + ME·E_regen(RF)`` per cycle, shape broadcast(me, rf) + (n_cycles,)."""
        me = np.asarray(me, dtype=float)[..., None]
        regen = np.stack([s.regen_j(rf, self.base.max_regen_w) for s in self.sums], axis=-1)
        return self.propel_j / me + me * regen

    def residual_pct(self, me, off, acc, rf):
        model = (
            self.nonlinear_part_j(me, rf)
            + np.asarray(off)[..., None] * self.moving_s
            + np.asarray(acc)[..., None] * self.duration_s
        )
        return (model - self.target_j) / self.target_j * 100.0


def _grid(name: str, box: tuple[float, float], locks: Mapping[str, float], step: float) -> np.ndarray:
    if name in locks:
        return np.array([float(locks[name])])
    low, high = box
    n = int(round((high - low) / step)) + 1
    return np.linspace(low, high, n)


def _solve_linear(problem: _Problem, rhs_j, locks: Mapping[str, float], boxes):
    """Bounded least squares for (offset, accessory) on relative residuals.

    ``rhs_j`` has shape G + (n_cycles,): target minus the nonlinear part.
    Returns offset, accessory (shape G) inside their boxes. Works cycle-major
    (one contiguous (G,) array per cycle), which is several times faster on
    the search grids than reducing over a short last axis.
    """
    w = 1.0 / problem.target_j  # relative residuals
    cols = {"offset_w": problem.moving_s * w, "accessory_w": problem.duration_s * w}
    scaled = rhs_j * w
    b = [scaled[..., k] for k in range(scaled.shape[-1])]  # per cycle, shape G
    grid_shape = scaled.shape[:-1]

    def dot(rows, col):
        out = rows[0] * col[0]
        for row, c in zip(rows[1:], col[1:], strict=True):
            out = out + row * c
        return out

    def minus(rows, x, col):
        return [row - x * c for row, c in zip(rows, col, strict=True)]

    free = [n for n in ("offset_w", "accessory_w") if n not in locks]
    fixed = {n: np.full(grid_shape, float(locks[n])) for n in ("offset_w", "accessory_w") if n in locks}
    for n, value in fixed.items():
        b = minus(b, value, cols[n])
    if not free:
        return fixed["offset_w"], fixed["accessory_w"]

    def solve_one(name, rows):
        col = cols[name]
        return np.clip(dot(rows, col) / (col @ col), *boxes[name])

    if len(free) == 1:
        out = {free[0]: solve_one(free[0], b), **fixed}
        return out["offset_w"], out["accessory_w"]

    # Both free: try the unconstrained solution and every active set; keep the best feasible.
    c1, c2 = cols["offset_w"], cols["accessory_w"]
    m = np.array([[c1 @ c1, c1 @ c2], [c1 @ c2, c2 @ c2]])
    inv = np.linalg.inv(m)
    r1, r2 = dot(b, c1), dot(b, c2)
    candidates = [(r1 * inv[0, 0] + r2 * inv[0, 1], r1 * inv[1, 0] + r2 * inv[1, 1])]
    for edge in boxes["offset_w"]:
        off = np.full(grid_shape, edge)
        candidates.append((off, solve_one("accessory_w", minus(b, off, c1))))
    for edge in boxes["accessory_w"]:
        acc = np.full(grid_shape, edge)
        candidates.append((solve_one("offset_w", minus(b, acc, c2)), acc))
    best_off = np.full(grid_shape, np.nan)
    best_acc = np.full(grid_shape, np.nan)
    best_err = np.full(grid_shape, np.inf)
    lo_o, hi_o = boxes["offset_w"]
    lo_a, hi_a = boxes["accessory_w"]
    for off, acc in candidates:
        feasible = (off >= lo_o - 1e-9) & (off <= hi_o + 1e-9) & (acc >= lo_a - 1e-9) & (acc <= hi_a + 1e-9)
        r = minus(minus(b, off, c1), acc, c2)
        err = dot(r, r)
        better = feasible & (err < best_err)
        np.copyto(best_err, err, where=better)
        np.copyto(best_off, off, where=better)
        np.copyto(best_acc, acc, where=better)
    return np.clip(best_off, lo_o, hi_o), np.clip(best_acc, lo_a, hi_a)


def _search(problem: _Problem, locks: Mapping[str, float], boxes, preferred_rf: float, coarse: int = 1):
    """Grid search in a box, then zoom in three times around the pick.

    Returns (params dict, exact?). Among exact fits the pick has the least
    violation of the plausible ranges, then the RF closest to
    ``preferred_rf``, then is closest to the plausible middle; without an
    exact fit, the smallest residual.
    """
    steps = {"marginal_efficiency": ME_STEP * coarse, "regen_fraction": RF_STEP * coarse}
    grids = {n: _grid(n, boxes[n], locks, steps[n]) for n in steps}
    found = _pick(problem, locks, boxes, preferred_rf, grids, EXACT_TOLERANCE_PCT)
    for k in range(1, 6):
        if np.abs(_residuals(problem, found)).max() < 1e-8:
            break
        for name in steps:
            if name not in locks:
                lo, hi = boxes[name]
                grids[name] = np.linspace(
                    max(lo, found[name] - 2 * steps[name]), min(hi, found[name] + 2 * steps[name]), 21
                )
                steps[name] /= 5.0
        # A tighter tolerance each round drives the residual of the pick to zero.
        found = _pick(problem, locks, boxes, preferred_rf, grids, EXACT_TOLERANCE_PCT * 10.0 ** (-2 * k))
    exact = bool(np.abs(_residuals(problem, found)).max() < EXACT_TOLERANCE_PCT)
    return found, exact


def _pick(problem: _Problem, locks: Mapping[str, float], boxes, preferred_rf: float, grids, tolerance_pct: float):
    me, rf = np.meshgrid(grids["marginal_efficiency"], grids["regen_fraction"], indexing="ij")
    nonlinear = problem.nonlinear_part_j(me, rf)
    off, acc = _solve_linear(problem, problem.target_j - nonlinear, locks, boxes)
    res = problem.residual_pct(me, off, acc, rf)
    worst = np.abs(res).max(axis=-1)
    rms = np.sqrt((res * res).mean(axis=-1))
    exact = worst < tolerance_pct
    normalised = {
        name: (value - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
        for name, value in (
            ("marginal_efficiency", me),
            ("offset_w", off),
            ("accessory_w", acc),
            ("regen_fraction", rf),
        )
        for lo, hi in [PLAUSIBLE_RANGES[name]]
    }
    centre = sum(normalised[n] ** 2 for n in ("marginal_efficiency", "offset_w", "accessory_w"))
    violation = sum(np.maximum(np.abs(x) - 1.0, 0.0) ** 2 for x in normalised.values())
    if exact.any():
        least = np.where(exact, violation, np.inf)
        keep = least <= least.min() + 1e-12
        rf_gap = np.where(keep, np.abs(rf - preferred_rf), np.inf)
        rf_best = rf_gap <= rf_gap.min() + 1e-12
        score = np.where(rf_best, centre, np.inf)
    else:
        # Smallest residual; near-ties broken by closeness to the plausible middle.
        score = np.where(rms <= rms.min() * (1 + 1e-9) + 1e-12, centre, np.inf)
    i = np.unravel_index(int(np.argmin(score)), score.shape)
    found = {
        "marginal_efficiency": float(me[i]),
        "offset_w": float(off[i]),
        "accessory_w": float(acc[i]),
        "regen_fraction": float(rf[i]),
    }
    return found


def _check_locks(locks: Mapping[str, float]) -> dict:
    clean = {}
    for name, value in locks.items():
        if name not in TUNED_PARAMETERS:
            raise ParameterError(f"cannot lock {name!r}; lockable parameters: {', '.join(TUNED_PARAMETERS)}")
        low, high = HARD_LIMITS[name]
        value = float(value)
        if not (math.isfinite(value) and low <= value <= high):
            raise ParameterError(f"locked {name} = {value:g} is out of range; allowed {low:g} to {high:g}")
        clean[name] = value
    return clean


def autofit(
    vehicle: Vehicle,
    *,
    cycles: Sequence[str] = CITY_HIGHWAY,
    locks: Mapping[str, float] | None = None,
    base: PowertrainParams | None = None,
    grade_pct: float = 0.0,
    preferred_regen_fraction: float = PREFERRED_REGEN_FRACTION,
    with_family: bool = True,
) -> FitResult:
    """Fit ME, offset, accessory load and RF to the vehicle's EPA data.

    Parameters
    ----------
    vehicle : Vehicle
        Needs measured EPA energy on every cycle in ``cycles``.
    cycles : sequence of str
        ``("udds", "hwfet")`` for City and Highway; add ``"us06"`` (or its
        parts) for a least-squares fit to three or more points.
    locks : mapping, optional
        Parameters held at a value (names from ``TUNED_PARAMETERS``).
    base : PowertrainParams, optional
        Supplies the cutoff speed and regen power limit (and locked values
        not in ``locks``); defaults to the vehicle's preset.

    Returns
    -------
    FitResult
        Parameters, residual per cycle in percent (model minus EPA, over
        EPA), whether the fit is plausible and exact, the parameters outside
        their plausible range, and the plausible family's ranges.
    """
    locks = _check_locks(locks or {})
    base = vehicle.preset if base is None else base
    problem = _Problem(vehicle, cycles, base, grade_pct)
    two_points = len(problem.cycles) == 2
    plausible_boxes = {n: _box(PLAUSIBLE_RANGES[n], locks.get(n)) for n in TUNED_PARAMETERS}
    hard_boxes = {n: _box(HARD_LIMITS[n], locks.get(n)) for n in TUNED_PARAMETERS}

    found, exact = _search(problem, locks, plausible_boxes, preferred_regen_fraction)
    in_plausible = True
    if not exact:
        wide, _ = _search(problem, locks, hard_boxes, preferred_regen_fraction, coarse=4)
        rms_plausible, rms_wide = _rms(problem, found), _rms(problem, wide)
        # Two points: leave the plausible ranges for any better fit. Three or
        # more: only when the fit is much better (a least-squares fit is never exact).
        if rms_wide < rms_plausible - 1e-9 and (two_points or rms_wide < 0.5 * rms_plausible):
            found, in_plausible = wide, False
            exact = bool(np.abs(_residuals(problem, found)).max() < EXACT_TOLERANCE_PCT)
    params = replace(base, **found)
    residuals = _residuals(problem, found)
    binding = _binding(found, locks, in_plausible)
    plausible = all(
        PLAUSIBLE_RANGES[n][0] - 1e-9 <= found[n] <= PLAUSIBLE_RANGES[n][1] + 1e-9 for n in TUNED_PARAMETERS
    )
    family = None
    if with_family and two_points:
        family = exact_fit_family(
            vehicle, cycles=problem.cycles, base=base, grade_pct=grade_pct, _problem=problem
        ).ranges()
    message = _message(exact, plausible, binding, two_points, residuals)
    return FitResult(
        params=params,
        cycles=problem.cycles,
        residual_pct={c: float(r) for c, r in zip(problem.cycles, residuals, strict=False)},
        plausible=plausible,
        exact=exact,
        binding_bounds=binding,
        locked=tuple(locks),
        family=family,
        message=message,
    )


def _box(limits, locked):
    return (locked, locked) if locked is not None else limits


def _residuals(problem: _Problem, p: dict) -> np.ndarray:
    return problem.residual_pct(p["marginal_efficiency"], p["offset_w"], p["accessory_w"], p["regen_fraction"])


def _rms(problem: _Problem, p: dict) -> float:
    r = _residuals(problem, p)
    return float(np.sqrt((r * r).mean()))


def _binding(found: dict, locks: Mapping[str, float], in_plausible: bool) -> tuple[str, ...]:
    out = []
    for name in TUNED_PARAMETERS:
        if name in locks:
            continue
        value = found[name]
        lo, hi = PLAUSIBLE_RANGES[name]
        hard_lo, hard_hi = HARD_LIMITS[name]
        tol = 1e-6 * max(1.0, abs(hi))
        if value <= hard_lo + tol:
            out.append(f"{name} at its hard lower limit {hard_lo:g}")
        elif value >= hard_hi - tol:
            out.append(f"{name} at its hard upper limit {hard_hi:g}")
        elif value < lo - tol:
            out.append(f"{name} below its plausible range ({value:.4g} < {lo:g})")
        elif value > hi + tol:
            out.append(f"{name} above its plausible range ({value:.4g} > {hi:g})")
        elif in_plausible and (abs(value - lo) <= tol or abs(value - hi) <= tol):
            edge = lo if abs(value - lo) <= tol else hi
            out.append(f"{name} at its plausible bound {edge:g}")
    return tuple(out)


def _message(exact: bool, plausible: bool, binding: tuple[str, ...], two_points: bool, residuals) -> str:
    worst = float(np.abs(residuals).max())
    if exact and plausible:
        return "exact fit inside the plausible ranges"
    if exact:
        return "exact fit, but outside the plausible ranges: " + "; ".join(binding)
    if not two_points:
        return f"least-squares fit over {len(residuals)} cycles, largest residual {worst:.2f} %" + (
            ("; bounds reached: " + "; ".join(binding)) if binding else ""
        )
    return f"no exact fit within the limits (largest residual {worst:.2f} %); bounds reached: " + (
        "; ".join(binding) or "none"
    )


def exact_fit_family(
    vehicle: Vehicle,
    *,
    marginal_efficiency=None,
    regen_fraction=None,
    cycles: Sequence[str] = CITY_HIGHWAY,
    base: PowertrainParams | None = None,
    grade_pct: float = 0.0,
    _problem: _Problem | None = None,
) -> FitFamily:
    """The (offset, accessory) that hit both EPA points exactly, over a (ME, RF) grid.

    Parameters
    ----------
    marginal_efficiency, regen_fraction : array_like, optional
        Grid axes; default 100 values each over ME 84-100 % and RF 70-100 %
        (a margin around the plausible ranges).

    Returns
    -------
    FitFamily
        ``offset_w`` and ``accessory_w`` of shape (n_me, n_rf) from the 2×2
        solve, and whether all four parameters are in their plausible ranges.
    """
    if len(cycles) != 2:
        raise FitError(f"the family of exact fits needs exactly 2 cycles, got {list(cycles)}")
    me = np.linspace(0.84, 1.00, 100) if marginal_efficiency is None else np.asarray(marginal_efficiency, dtype=float)
    rf = np.linspace(0.70, 1.00, 100) if regen_fraction is None else np.asarray(regen_fraction, dtype=float)
    problem = _problem or _Problem(vehicle, cycles, vehicle.preset if base is None else base, grade_pct)
    rhs = problem.target_j - problem.nonlinear_part_j(me[:, None], rf[None, :])
    (t1, t2), (d1, d2) = problem.moving_s, problem.duration_s
    det = t1 * d2 - t2 * d1
    off = (rhs[..., 0] * d2 - rhs[..., 1] * d1) / det
    acc = (t1 * rhs[..., 1] - t2 * rhs[..., 0]) / det
    me_ok = _within(me, "marginal_efficiency")[:, None]
    rf_ok = _within(rf, "regen_fraction")[None, :]
    plausible = me_ok & rf_ok & _within(off, "offset_w") & _within(acc, "accessory_w")
    return FitFamily(marginal_efficiency=me, regen_fraction=rf, offset_w=off, accessory_w=acc, plausible=plausible)


def _within(values, name):
    lo, hi = PLAUSIBLE_RANGES[name]
    return (values >= lo - 1e-9) & (values <= hi + 1e-9)
