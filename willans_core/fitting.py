"""Tuning the four powertrain parameters to EPA data (docs/METHOD.md §5).

For fixed ME and RF, cycle-average battery power is linear in offset and
accessory load, so every (ME, RF) has exactly one (offset, accessory) that
hits both EPA points: a 2×2 solve. The set of exact fits is a surface over
(ME, RF) (:func:`exact_fit_family`); :func:`autofit` picks one of them by a
stated rule, or the best least-squares fit where no exact one exists.

Selection rule (the thesis's convention made explicit):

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

One fit engine: :class:`FitProblem` holds the cycle sums and EPA targets of
R vehicles (axis 0) on C ≥ 2 cycles (last axis), and :func:`fit_problem`
searches all of them at once: a (ME, RF) grid per vehicle, at every grid
point the bounded least-squares (offset, accessory) in closed form, then
five zooms around the pick. :func:`autofit` is that engine on one vehicle;
the fleet fit (:func:`fit_vehicles`) is the same engine on many.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from . import guards as _guards
from .cycles import load_cycle
from .epa import battery_kw_cycle_avg, require_epa_dc_wh_per_mi
from .errors import FitError, ParameterError
from .netline import CITY_HIGHWAY
from .powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, TUNED_PARAMETERS, PowertrainParams
from .simulation import CycleSums, cycle_sums, params_to_public, vehicle_arrays
from .vehicles import Vehicle

#: Residual below which a fit counts as exact [%].
EXACT_TOLERANCE_PCT = 0.01
#: Regen fraction the thesis uses unless the data need less (Table 4.6).
PREFERRED_REGEN_FRACTION = 0.94
#: Grid steps of the search (ME and RF, fractions); the hard-limit search is WIDE_COARSENING× coarser.
ME_STEP = 0.0005
RF_STEP = 0.005
WIDE_COARSENING = 4
#: Zoom rounds after the first grid (each 5× finer, 21 points across ±2 steps).
ZOOMS = 5
#: Grid points × cycles per block of vehicles (keeps the work arrays in cache).
_BLOCK_POINTS = 1 << 17
_LINEAR = ("offset_w", "accessory_w")


@dataclass(frozen=True, kw_only=True)
class BoundHit:
    """A fitted parameter at or beyond one of its bounds (a structured fit diagnostic).

    ``kind`` is one of ``"hard-lower"``, ``"hard-upper"`` (at a hard limit),
    ``"below-plausible"``, ``"above-plausible"`` (outside the plausible range)
    or ``"plausible-bound"`` (on the edge of the plausible range).
    """

    parameter: str
    kind: str
    value: float
    limit: float

    def __str__(self) -> str:
        name, v, lim = self.parameter, self.value, self.limit
        return {
            "hard-lower": f"{name} at its hard lower limit {lim:g}",
            "hard-upper": f"{name} at its hard upper limit {lim:g}",
            "below-plausible": f"{name} below its plausible range ({v:.4g} < {lim:g})",
            "above-plausible": f"{name} above its plausible range ({v:.4g} > {lim:g})",
            "plausible-bound": f"{name} at its plausible bound {lim:g}",
        }[self.kind]

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {"parameter": self.parameter, "kind": self.kind, "value": self.value, "limit": self.limit}


@dataclass(frozen=True, kw_only=True)
class FamilyRanges:
    """Range of each parameter across the plausible exact fits (None if empty)."""

    count: int
    total: int
    ranges: dict

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {"plausible_count": self.count, "grid_points": self.total, **self.ranges}


@dataclass(frozen=True, kw_only=True)
class FitResult:
    """Outcome of :func:`autofit`.

    ``status`` is ``"exact"`` (exact and plausible), ``"exact-implausible"``,
    ``"least-squares"`` (three or more cycles) or ``"no-exact-fit"``;
    ``message`` says the same in words.
    """

    params: PowertrainParams
    cycles: tuple[str, ...]
    residual_pct: dict
    plausible: bool
    exact: bool
    binding_bounds: tuple[BoundHit, ...]
    locked: tuple[str, ...]
    family: FamilyRanges | None
    status: str
    message: str

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "params": params_to_public(self.params),
            "cycles": list(self.cycles),
            "residual_pct": self.residual_pct,
            "plausible": self.plausible,
            "exact": self.exact,
            "status": self.status,
            "binding_bounds": [b.to_dict() for b in self.binding_bounds],
            "locked": list(self.locked),
            "family": None if self.family is None else self.family.to_dict(),
            "message": self.message,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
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


class FitProblem:
    """The fit engine's input: cycle sums and EPA targets of R vehicles on C ≥ 2 cycles.

    Parameters
    ----------
    sums : sequence of CycleSums
        One per cycle, each with batch shape (R,) (vehicles along axis 0).
    target_j : array_like, shape (R, C)
        EPA net battery energy per cycle [J].
    max_regen_w : array_like, shape (R,) or scalar
        Regen power limit of each vehicle [W] (``inf`` for none).
    cycles : sequence of str
        Cycle ids, for messages and results.
    """

    def __init__(self, sums: Sequence[CycleSums], target_j, max_regen_w, cycles: Sequence[str]):
        target = np.atleast_2d(np.asarray(target_j, dtype=float))
        n, c = target.shape
        if c < 2 or len(sums) != c or len(cycles) != c:
            raise FitError(f"a fit needs at least 2 cycles with EPA data, got {list(cycles)}")
        if not np.all(np.isfinite(target) & (target > 0.0)):
            raise FitError("every EPA target energy must be a positive finite number")
        self.cycles = tuple(cycles)
        self.sums = tuple(sums)
        self.target_j = target
        self.max_regen_w = np.broadcast_to(np.asarray(max_regen_w, dtype=float), (n,))
        self.moving_s = np.array([s.moving_s for s in sums])
        self.duration_s = np.array([s.duration_s for s in sums])
        self.propel_j = np.stack([np.broadcast_to(s.tractive_propel_j, (n,)) for s in sums], axis=-1)
        # Columns of the relative residuals of offset and accessory, and their normal matrix (per vehicle).
        self.c1 = self.moving_s / target
        self.c2 = self.duration_s / target
        self.m11 = (self.c1 * self.c1).sum(-1)
        self.m12 = (self.c1 * self.c2).sum(-1)
        self.m22 = (self.c2 * self.c2).sum(-1)

    def __len__(self) -> int:
        return len(self.target_j)

    @classmethod
    def for_vehicles(
        cls,
        vehicles: Sequence[Vehicle],
        cycles: Sequence[str] = CITY_HIGHWAY,
        *,
        base: PowertrainParams | None = None,
        grade_pct: float = 0.0,
        target_j=None,
    ) -> FitProblem:
        """A problem for vehicles (axis 0) on built-in cycles.

        ``base`` (default: each vehicle's preset) supplies the cutoff and regen
        limit; ``target_j`` (R, C) defaults to the vehicles' measured EPA energy.
        """
        cycles = tuple(cycles)
        loaded = [load_cycle(c) for c in cycles]
        presets = [v.preset if base is None else base for v in vehicles]
        if target_j is None:
            target_j = [
                [
                    battery_kw_cycle_avg(require_epa_dc_wh_per_mi(v, c), cyc) * 1000.0 * cyc.duration_s
                    for c, cyc in zip(cycles, loaded, strict=True)
                ]
                for v in vehicles
            ]
        cutoffs = np.array([p.cutoff_mps for p in presets])
        cutoff: float | np.ndarray = cutoffs
        if np.all(cutoffs == cutoffs[0]):
            cutoff = float(cutoffs[0]) if len(cutoffs) else 0.0
        arrays = vehicle_arrays(vehicles)
        sums = [cycle_sums(cyc, **arrays, cutoff_mps=cutoff, grade_pct=grade_pct) for cyc in loaded]
        return cls(sums, np.reshape(target_j, (len(vehicles), len(cycles))), [p.max_regen_w for p in presets], cycles)

    def take(self, rows: np.ndarray) -> FitProblem:
        """The problem of a subset of the vehicles."""
        rows = np.asarray(rows)
        if rows.size == len(self) and np.array_equal(rows, np.arange(len(self))):
            return self
        return FitProblem([s.take(rows) for s in self.sums], self.target_j[rows], self.max_regen_w[rows], self.cycles)

    def regen_j(self, regen_fraction: np.ndarray) -> np.ndarray:
        """``E_regen`` [J] per vehicle, RF value and cycle: rf (R, B) gives (R, B, C)."""
        rf_t = np.asarray(regen_fraction, dtype=float).T
        return np.stack([s.regen_j(rf_t, self.max_regen_w).T for s in self.sums], axis=-1)

    def nonlinear_j(self, me: np.ndarray, rf: np.ndarray) -> list[np.ndarray]:
        """``E_TR+/ME + ME·E_regen(RF)`` per cycle: me (R, A), rf (R, B) give C arrays (R, A, B)."""
        regen = self.regen_j(rf)
        me3 = me[:, :, None]
        inv = 1.0 / me3
        return [self.propel_j[:, k, None, None] * inv + me3 * regen[:, None, :, k] for k in range(len(self.cycles))]

    def residual_pct(self, me, off, acc, rf) -> np.ndarray:
        """Model minus EPA over EPA [%] per vehicle and cycle for one parameter set per vehicle, shape (R, C)."""
        col = lambda x: np.broadcast_to(np.asarray(x, dtype=float), (len(self),))[:, None]  # noqa: E731
        nonlinear = np.stack(self.nonlinear_j(col(me), col(rf)), axis=-1)[:, 0, 0, :]
        model = nonlinear + col(off) * self.moving_s + col(acc) * self.duration_s
        return (model - self.target_j) / self.target_j * 100.0

    def exact_linear(self, me: np.ndarray, rf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (offset, accessory) of the unbounded least-squares solve at each grid point, (R, A, B) each.

        With two cycles it hits both targets exactly (the 2×2 solve of MODEL §5).
        """
        r1, r2 = self._normal_rhs(self.nonlinear_j(me, rf))
        det = self._det(require=True)[:, None, None]
        m11, m12, m22 = (m[:, None, None] for m in (self.m11, self.m12, self.m22))
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def _normal_rhs(self, nonlinear: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        r1 = r2 = None
        for k, n_k in enumerate(nonlinear):
            b_k = 1.0 - n_k / self.target_j[:, k, None, None]
            t1 = b_k * self.c1[:, k, None, None]
            t2 = b_k * self.c2[:, k, None, None]
            r1 = t1 if r1 is None else r1 + t1
            r2 = t2 if r2 is None else r2 + t2
        return r1, r2  # type: ignore[return-value]

    def _det(self, *, require: bool) -> np.ndarray:
        det = self.m11 * self.m22 - self.m12 * self.m12
        singular = det <= 1e-9 * self.m11 * self.m22
        if require and np.any(singular):
            raise FitError(
                f"the cycles {', '.join(self.cycles)} cannot separate the offset from the accessory load "
                "(they spend the same share of time moving); fit on cycles with different idle time, "
                "such as udds and hwfet, or lock offset_w or accessory_w"
            )
        return np.where(singular, np.nan, det)


def _evaluate(
    problem: FitProblem, me: np.ndarray, rf: np.ndarray, boxes: Mapping, tolerance_pct: float | None = None
) -> dict:
    """Bounded least-squares (offset, accessory) at every (ME, RF) grid point, with the residuals.

    me (R, A), rf (R, B); every result (R, A, B). The relative residuals are
    linear in (offset, accessory), so their squared sum is a convex quadratic:
    its minimum in the box is the unbounded solution x* when that lies inside,
    else on one of the four edges, each a 1-D least squares in closed form.
    x* is linear in the nonlinear part ``E_TR+/ME + ME·E_regen(RF)`` of each
    cycle, so it is ``K + B/ME + ME·Q(RF)`` per vehicle: three operations a
    grid point. The edges are evaluated only at the points whose x* lies
    outside the box (gathered flat), and with two cycles the residual of an
    inside point is zero (the 2×2 solve is exact). Given ``tolerance_pct``
    (two cycles), points that can be neither exact nor the least residual of
    their vehicle are left out (:func:`_open_points`): their residuals read inf.
    """
    n_rows, n_a, n_b = len(problem), me.shape[1], rf.shape[1]
    shape = (n_rows, n_a, n_b)
    per_row = n_a * n_b
    n_cycles = len(problem.cycles)
    y, p, c1, c2 = problem.target_j, problem.propel_j, problem.c1, problem.c2
    regen = problem.regen_j(rf)  # (R, B, C)
    inv_me = 1.0 / me
    # r_j = Σ_k c_jk·(1 - N_k/y_k) = α_j - β_j/ME - ME·γ_j(RF), N_k = P_k/ME + ME·G_k(RF)
    alpha = np.stack([c1.sum(-1), c2.sum(-1)])  # (2, R)
    beta = np.stack([(c1 * p / y).sum(-1), (c2 * p / y).sum(-1)])  # (2, R)
    gamma = np.stack([((c1 / y)[:, None, :] * regen).sum(-1), ((c2 / y)[:, None, :] * regen).sum(-1)])  # (2,R,B)
    lo_o, hi_o = boxes["offset_w"]
    lo_a, hi_a = boxes["accessory_w"]
    both_free = lo_o < hi_o and lo_a < hi_a
    det = problem._det(require=both_free)
    m11, m12, m22 = problem.m11, problem.m12, problem.m22

    def affine(coef: tuple) -> np.ndarray:  # K + B/ME + ME·Q on the grid, from per-vehicle (K, B) and Q (R, B)
        k, b, q = coef
        return (k[:, None] + b[:, None] * inv_me)[:, :, None] + me[:, :, None] * q[:, None, :]

    def solve(j_first, j_second, m_first, m_cross):  # coefficients of x* = (m·r_j - m12·r_other)/det
        k = (m_first * alpha[j_first] - m_cross * alpha[j_second]) / det
        b = -(m_first * beta[j_first] - m_cross * beta[j_second]) / det
        q = -(m_first[:, None] * gamma[j_first] - m_cross[:, None] * gamma[j_second]) / det[:, None]
        return k, b, q

    if both_free:
        o_star = affine(solve(0, 1, m22, m12))
        a_star = affine(solve(1, 0, m11, m12))
        do = np.clip(o_star, lo_o, hi_o) - o_star
        da = np.clip(a_star, lo_a, hi_a) - a_star
        inside = (do == 0.0) & (da == 0.0)
        off, acc = o_star, a_star.copy()
        if n_cycles == 2 and tolerance_pct is not None:
            idx = _open_points(problem, do, da, inside, tolerance_pct)
        else:
            idx = np.flatnonzero(~inside)
        off = off.copy()
    else:
        inside = np.zeros(shape, dtype=bool)
        off, acc = np.empty(shape), np.empty(shape)
        idx = np.arange(off.size)
    rows = idx // per_row
    if idx.size:  # the edge candidates, at the points outside the box
        ia, ib = (idx % per_row) // n_b, idx % n_b
        g_me, g_inv = me[rows, ia], inv_me[rows, ia]
        g1 = alpha[0, rows] - beta[0, rows] * g_inv - g_me * gamma[0, rows, ib]
        g2 = alpha[1, rows] - beta[1, rows] * g_inv - g_me * gamma[1, rows, ib]
        g11, g12, g22 = m11[rows], m12[rows], m22[rows]

        def objective(o, a):  # Σ residual² less the constant Σ b²
            return o * (g11 * o + 2.0 * g12 * a - 2.0 * g1) + a * (g22 * a - 2.0 * g2)

        candidates = [
            (np.full_like(g1, e), np.clip((g2 - g12 * e) / g22, lo_a, hi_a)) for e in dict.fromkeys((lo_o, hi_o))
        ]
        candidates += [
            (np.clip((g1 - g12 * e) / g11, lo_o, hi_o), np.full_like(g1, e)) for e in dict.fromkeys((lo_a, hi_a))
        ]
        best_o, best_a = candidates[0]
        best_f = objective(best_o, best_a)
        for o, a in candidates[1:]:  # ties keep the earlier candidate (the offset edges first)
            f = objective(o, a)
            better = f < best_f
            best_o, best_a, best_f = np.where(better, o, best_o), np.where(better, a, best_a), np.minimum(f, best_f)
        off.ravel()[idx], acc.ravel()[idx] = best_o, best_a
    if both_free and n_cycles == 2:
        # C·x* = b exactly, so the residual at x is C·(x - x*): zero inside, computed on the edges only.
        worst = np.where(inside, 0.0, np.inf)
        rms = worst.copy()
        if idx.size:
            dx, dy = best_o - o_star.ravel()[idx], best_a - a_star.ravel()[idx]
            res = [100.0 * (dx * c1[rows, k] + dy * c2[rows, k]) for k in range(2)]
            worst.ravel()[idx] = np.maximum(np.abs(res[0]), np.abs(res[1]))
            rms.ravel()[idx] = np.sqrt(0.5 * (res[0] * res[0] + res[1] * res[1]))
        return {"offset_w": off, "accessory_w": acc, "worst_pct": worst, "rms_pct": rms}
    worst = sq = np.zeros(())  # broadcast up to the residuals' shape on the first cycle
    me3 = me[:, :, None]
    for k in range(n_cycles):  # model minus EPA, over EPA [%]
        y_k = y[:, k, None, None]
        n_k = p[:, k, None, None] / me3 + me3 * regen[:, None, :, k]
        res_k = (n_k + off * problem.moving_s[k] + acc * problem.duration_s[k] - y_k) / y_k * 100.0
        worst = np.maximum(worst, np.abs(res_k))
        sq = sq + res_k * res_k
    return {"offset_w": off, "accessory_w": acc, "worst_pct": worst, "rms_pct": np.sqrt(sq / n_cycles)}


def _open_points(problem: FitProblem, do, da, inside, tolerance_pct: float) -> np.ndarray:
    """Flat indices of the outside points whose bounded fit may be exact or the vehicle's least residual.

    With two cycles the squared relative residual at x is ``(x - x*)ᵀM(x - x*)``. Over the box it is
    at least ``λ_min(M)·q`` (``q`` the squared distance from x* to the box) and at most its value at
    the clipped x*. A point may be exact only if ``100·sqrt(λ_min·q/2)`` is under the tolerance, and
    may hold a vehicle's least residual only if its lower bound is under the vehicle's best upper
    bound; only those are evaluated (this is what makes the fleet fit fast).
    """
    m11, m12, m22 = problem.m11, problem.m12, problem.m22
    lam = 0.5 * (m11 + m22) - np.sqrt((0.5 * (m11 - m22)) ** 2 + m12 * m12)
    q = do * do + da * da
    n = len(problem)
    candidate = ~inside & (q < (2.0 * (tolerance_pct / 100.0) ** 2 / lam)[:, None, None])
    open_rows = np.flatnonzero(~inside.reshape(n, -1).any(axis=1))
    if open_rows.size:  # no sure exact fit: also every point that may hold the least residual
        dos, das = do[open_rows], da[open_rows]
        upper = m11[open_rows, None, None] * dos * dos
        upper += 2.0 * m12[open_rows, None, None] * dos * das
        upper += m22[open_rows, None, None] * das * das
        best_upper = upper.reshape(open_rows.size, -1).min(axis=1)
        candidate[open_rows] |= (
            lam[open_rows, None, None] * q[open_rows] <= (best_upper * (1.0 + 1e-6) + 1e-26)[:, None, None]
        )
    return np.flatnonzero(candidate)


def _normalised(name: str, value):
    lo, hi = PLAUSIBLE_RANGES[name]
    return (value - 0.5 * (lo + hi)) / (0.5 * (hi - lo))


def _pick(problem, me, rf, boxes, tolerance_pct: float, preferred_rf: float) -> dict:
    """The selection rule (module doc) per vehicle on grids me (R, A), rf (R, B), in blocks of vehicles."""
    n = len(problem)
    per_block = max(1, _BLOCK_POINTS // (me.shape[1] * rf.shape[1] * len(problem.cycles)))
    parts = []
    for i in range(0, n, per_block):
        rows = np.arange(i, min(n, i + per_block))
        parts.append(_pick_block(problem.take(rows), me[rows], rf[rows], boxes, tolerance_pct, preferred_rf))
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


def _pick_block(problem, me, rf, boxes, tolerance_pct, preferred_rf) -> dict:
    ev = _evaluate(problem, me, rf, boxes, tolerance_pct)
    off, acc, worst, rms = ev["offset_w"], ev["accessory_w"], ev["worst_pct"], ev["rms_pct"]
    n = len(problem)
    exact = worst < tolerance_pct
    n_me = _normalised("marginal_efficiency", me)[:, :, None]
    n_rf = _normalised("regen_fraction", rf)[:, None, :]
    n_off, n_acc = _normalised("offset_w", off), _normalised("accessory_w", acc)
    centre = n_me * n_me + n_off * n_off + n_acc * n_acc
    violation = sum(np.maximum(np.abs(x) - 1.0, 0.0) ** 2 for x in (n_me, n_off, n_acc, n_rf))
    flat = lambda x: x.reshape(n, -1)  # noqa: E731
    any_exact = flat(exact).any(axis=1)
    least = np.where(exact, violation, np.inf)
    keep = least <= flat(least).min(axis=1)[:, None, None] + 1e-12
    rf_gap = np.where(keep, np.abs(rf - preferred_rf)[:, None, :], np.inf)
    rf_best = rf_gap <= flat(rf_gap).min(axis=1)[:, None, None] + 1e-12
    near = rms <= (flat(rms).min(axis=1) * (1 + 1e-9) + 1e-12)[:, None, None]
    score = np.where(np.where(any_exact[:, None, None], rf_best, near), centre, np.inf)
    ia, ib = np.unravel_index(np.argmin(flat(score), axis=1), score.shape[1:])
    r = np.arange(n)
    return {
        "marginal_efficiency": me[r, ia],
        "offset_w": off[r, ia, ib],
        "accessory_w": acc[r, ia, ib],
        "regen_fraction": rf[r, ib],
        "worst_pct": worst[r, ia, ib],
        "rms_pct": rms[r, ia, ib],
        "any_exact": any_exact,
    }


def _grid(box: tuple[float, float], step: float) -> np.ndarray:
    low, high = box
    if low == high:
        return np.array([low])
    return np.linspace(low, high, int(round((high - low) / step)) + 1)


def _search(problem: FitProblem, boxes: Mapping, *, coarse: int, plausible_box: bool, preferred_rf: float) -> dict:
    """A grid over the box, then :data:`ZOOMS` zooms around each vehicle's pick.

    In the plausible box every exact fit violates nothing, so the RF rule
    decides first: the grid column(s) nearest the preferred RF are tried
    alone, and only vehicles with no exact fit there are searched over the
    whole grid (the same pick, found sooner).
    """
    n = len(problem)
    steps = {"marginal_efficiency": ME_STEP * coarse, "regen_fraction": RF_STEP * coarse}
    me0 = _grid(boxes["marginal_efficiency"], steps["marginal_efficiency"])
    rf0 = _grid(boxes["regen_fraction"], steps["regen_fraction"])
    tile = lambda g, k: np.tile(g, (k, 1))  # noqa: E731
    found = None
    todo = np.arange(n)
    if plausible_box and rf0.size > 1:
        gap = np.abs(rf0 - preferred_rf)
        cols = rf0[gap <= gap.min() + 1e-12]
        found = _pick(problem, tile(me0, n), tile(cols, n), boxes, EXACT_TOLERANCE_PCT, preferred_rf)
        todo = np.flatnonzero(~found["any_exact"])
    if todo.size:
        sub = problem.take(todo)
        rest = _pick(sub, tile(me0, todo.size), tile(rf0, todo.size), boxes, EXACT_TOLERANCE_PCT, preferred_rf)
        if found is None:
            found = rest
        else:
            for key in found:
                found[key][todo] = rest[key]
    assert found is not None
    t = np.linspace(0.0, 1.0, 21)
    for k in range(1, ZOOMS + 1):
        todo = np.flatnonzero(found["worst_pct"] >= 1e-8)
        if not todo.size:
            break
        grids = {}
        for name in steps:
            lo, hi = boxes[name]
            if lo == hi:
                grids[name] = np.full((todo.size, 1), lo)
                continue
            low = np.maximum(lo, found[name][todo] - 2 * steps[name])
            high = np.minimum(hi, found[name][todo] + 2 * steps[name])
            grids[name] = low[:, None] + (high - low)[:, None] * t
            steps[name] /= 5.0
        # A tighter tolerance each round drives the residual of the pick to zero.
        new = _pick(
            problem.take(todo),
            grids["marginal_efficiency"],
            grids["regen_fraction"],
            boxes,
            EXACT_TOLERANCE_PCT * 10.0 ** (-2 * k),
            preferred_rf,
        )
        for key in found:
            found[key][todo] = new[key]
    return found


def check_locks(locks: Mapping[str, float]) -> dict[str, float]:
    """Validated locks: tuned-parameter names with values inside the hard limits."""
    clean = {}
    for name, value in locks.items():
        if name not in TUNED_PARAMETERS:
            raise ParameterError(f"cannot lock {name!r}; lockable parameters: {', '.join(TUNED_PARAMETERS)}")
        low, high = HARD_LIMITS[name]
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"locked {name} must be a number, got {value!r}") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise ParameterError(f"locked {name} = {value:g} is out of range; allowed {low:g} to {high:g}")
        clean[name] = value
    _guards.check_not_all_locked(clean, TUNED_PARAMETERS)
    return clean


def _boxes(limits: Mapping, locks: Mapping[str, float]) -> dict:
    return {n: (locks[n], locks[n]) if n in locks else tuple(limits[n]) for n in TUNED_PARAMETERS}


def fit_problem(
    problem: FitProblem,
    *,
    locks: Mapping[str, float] | None = None,
    preferred_regen_fraction: float = PREFERRED_REGEN_FRACTION,
) -> dict:
    """Run the fit engine on every vehicle of ``problem`` (the rule in the module doc).

    Returns
    -------
    dict
        Arrays of shape (R,): the four parameters, ``worst_pct`` and ``rms_pct``
        (residuals at the pick [%]), ``exact``, ``plausible`` and
        ``in_plausible_search`` (the pick comes from the plausible box).
    """
    locks = check_locks(locks or {})
    two_points = len(problem.cycles) == 2
    found = _search(
        problem,
        _boxes(PLAUSIBLE_RANGES, locks),
        coarse=1,
        plausible_box=True,
        preferred_rf=preferred_regen_fraction,
    )
    in_plausible = np.ones(len(problem), dtype=bool)
    redo = np.flatnonzero(found["worst_pct"] >= EXACT_TOLERANCE_PCT)
    if redo.size:
        wide = _search(
            problem.take(redo),
            _boxes(HARD_LIMITS, locks),
            coarse=WIDE_COARSENING,
            plausible_box=False,
            preferred_rf=preferred_regen_fraction,
        )
        rms_p, rms_w = found["rms_pct"][redo], wide["rms_pct"]
        # Two points: leave the plausible ranges for any better fit. Three or
        # more: only when the fit is much better (a least-squares fit is never exact).
        better = (rms_w < rms_p - 1e-9) & (two_points | (rms_w < 0.5 * rms_p))
        take = redo[better]
        for key in found:
            found[key][take] = wide[key][better]
        in_plausible[take] = False
    plausible = np.ones(len(problem), dtype=bool)
    for name in TUNED_PARAMETERS:
        lo, hi = PLAUSIBLE_RANGES[name]
        plausible &= (found[name] >= lo - 1e-9) & (found[name] <= hi + 1e-9)
    out = {name: found[name] for name in TUNED_PARAMETERS}
    out.update(
        worst_pct=found["worst_pct"],
        rms_pct=found["rms_pct"],
        exact=found["worst_pct"] < EXACT_TOLERANCE_PCT,
        plausible=plausible,
        in_plausible_search=in_plausible,
    )
    return out


def fit_vehicles(
    vehicles: Sequence[Vehicle],
    cycles: Sequence[str] = CITY_HIGHWAY,
    *,
    locks: Mapping[str, float] | None = None,
    target_j=None,
    preferred_regen_fraction: float = PREFERRED_REGEN_FRACTION,
) -> dict:
    """Auto-fit many vehicles at once (each with its preset's cutoff and regen limit); see :func:`fit_problem`."""
    problem = FitProblem.for_vehicles(vehicles, cycles, target_j=target_j)
    return fit_problem(problem, locks=locks, preferred_regen_fraction=preferred_regen_fraction)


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
    """Fit ME, offset, accessory load and RF to the vehicle's EPA data (the fit engine on one vehicle).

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
        Supplies the cutoff speed and regen power limit; defaults to the vehicle's preset.
    grade_pct : float
        Road grade [%] (rise over run × 100) on every step; 0 is the flat road EPA's tests use.
    preferred_regen_fraction : float
        The RF the fit keeps unless the data need less (a fraction; the thesis's 0.94, Table 4.6):
        two points cannot pin down four parameters, so RF is held where the data allow it.
    with_family : bool
        Also compute the plausible family's ranges (two-point fits only); False skips that grid.

    Returns
    -------
    FitResult
        Parameters, residual per cycle in percent (model minus EPA, over
        EPA), whether the fit is plausible and exact, the parameters at or
        outside their bounds, and the plausible family's ranges.
    """
    _guards.check_type(vehicle, Vehicle, "vehicle")
    cycles = _guards.check_cycle_ids(cycles, what="a fit")
    _guards.check_not_all_locked(locks, TUNED_PARAMETERS)
    grade_pct = _guards.check_grade(grade_pct)
    preferred_regen_fraction = _guards.check_real(preferred_regen_fraction, "preferred_regen_fraction", 0.0, 1.0)
    if base is not None:
        _guards.check_type(base, PowertrainParams, "base")
    locks = check_locks(locks or {})
    base = vehicle.preset if base is None else base
    problem = FitProblem.for_vehicles([vehicle], cycles, base=base, grade_pct=grade_pct)
    fit = fit_problem(problem, locks=locks, preferred_regen_fraction=preferred_regen_fraction)
    found = {name: float(fit[name][0]) for name in TUNED_PARAMETERS}
    residuals = problem.residual_pct(*(found[n] for n in TUNED_PARAMETERS))[0]
    exact, plausible = bool(np.abs(residuals).max() < EXACT_TOLERANCE_PCT), bool(fit["plausible"][0])
    binding = binding_bounds(found, locks, in_plausible=bool(fit["in_plausible_search"][0]))
    family = None
    two_points = len(cycles) == 2
    if with_family and two_points:
        family = _family(problem, None, None).ranges()
    status = (
        ("exact" if plausible else "exact-implausible")
        if exact
        else ("no-exact-fit" if two_points else "least-squares")
    )
    return FitResult(
        params=replace(base, **found),
        cycles=cycles,
        residual_pct={c: float(r) for c, r in zip(cycles, residuals, strict=True)},
        plausible=plausible,
        exact=exact,
        binding_bounds=binding,
        locked=tuple(locks),
        family=family,
        status=status,
        message=_message(status, binding, residuals),
    )


def binding_bounds(
    found: Mapping[str, float], locks: Mapping[str, float], *, in_plausible: bool
) -> tuple[BoundHit, ...]:
    """The fitted (unlocked) parameters at a hard limit, outside their plausible range, or on its edge."""
    out = []
    for name in TUNED_PARAMETERS:
        if name in locks:
            continue
        value = float(found[name])
        lo, hi = PLAUSIBLE_RANGES[name]
        hard_lo, hard_hi = HARD_LIMITS[name]
        tol = 1e-6 * max(1.0, abs(hi))
        if value <= hard_lo + tol:
            out.append(BoundHit(parameter=name, kind="hard-lower", value=value, limit=hard_lo))
        elif value >= hard_hi - tol:
            out.append(BoundHit(parameter=name, kind="hard-upper", value=value, limit=hard_hi))
        elif value < lo - tol:
            out.append(BoundHit(parameter=name, kind="below-plausible", value=value, limit=lo))
        elif value > hi + tol:
            out.append(BoundHit(parameter=name, kind="above-plausible", value=value, limit=hi))
        elif in_plausible and (abs(value - lo) <= tol or abs(value - hi) <= tol):
            edge = lo if abs(value - lo) <= tol else hi
            out.append(BoundHit(parameter=name, kind="plausible-bound", value=value, limit=edge))
    return tuple(out)


def _message(status: str, binding: tuple[BoundHit, ...], residuals) -> str:
    worst = float(np.abs(residuals).max())
    bounds = "; ".join(str(b) for b in binding)
    if status == "exact":
        return "exact fit inside the plausible ranges"
    if status == "exact-implausible":
        return "exact fit, but outside the plausible ranges: " + bounds
    if status == "least-squares":
        return f"least-squares fit over {len(residuals)} cycles, largest residual {worst:.2f} %" + (
            ("; bounds reached: " + bounds) if bounds else ""
        )
    return f"no exact fit within the limits (largest residual {worst:.2f} %); bounds reached: " + (bounds or "none")


def exact_fit_family(
    vehicle: Vehicle,
    *,
    marginal_efficiency=None,
    regen_fraction=None,
    cycles: Sequence[str] = CITY_HIGHWAY,
    base: PowertrainParams | None = None,
    grade_pct: float = 0.0,
) -> FitFamily:
    """The (offset, accessory) that hit both EPA points exactly, over a (ME, RF) grid.

    Parameters
    ----------
    vehicle : Vehicle
        Needs measured EPA energy on both ``cycles``.
    marginal_efficiency, regen_fraction : array_like, optional
        Grid axes; default 100 values each over ME 84-100 % and RF 70-100 %
        (a margin around the plausible ranges).
    cycles : sequence of str
        The two cycles the fits hit exactly; City and Highway (``("udds", "hwfet")``) by default.
    base : PowertrainParams, optional
        Supplies the cutoff speed and regen power limit; defaults to the vehicle's preset.
    grade_pct : float
        Road grade [%] (rise over run × 100) on every step; 0 is the flat road EPA's tests use.

    Returns
    -------
    FitFamily
        ``offset_w`` and ``accessory_w`` of shape (n_me, n_rf) from the 2×2
        solve, and whether all four parameters are in their plausible ranges.
    """
    _guards.check_type(vehicle, Vehicle, "vehicle")
    cycles = _guards.check_cycle_ids(cycles, exactly=2, what="the family of exact fits")
    grade_pct = _guards.check_grade(grade_pct)
    if base is not None:
        _guards.check_type(base, PowertrainParams, "base")
    for axis, values in (("marginal_efficiency", marginal_efficiency), ("regen_fraction", regen_fraction)):
        if values is not None and not np.isfinite(np.asarray(values, dtype=float)).all():
            raise ParameterError(f"the {axis} grid holds a value that is not a finite number")
    cycles = tuple(cycles)
    if len(cycles) != 2 or cycles[0] == cycles[1]:
        raise FitError(f"the family of exact fits needs exactly 2 different cycles, got {list(cycles)}")
    problem = FitProblem.for_vehicles(
        [vehicle], cycles, base=vehicle.preset if base is None else base, grade_pct=grade_pct
    )
    return _family(problem, marginal_efficiency, regen_fraction)


def _family(problem: FitProblem, marginal_efficiency, regen_fraction) -> FitFamily:
    me = np.linspace(0.84, 1.00, 100) if marginal_efficiency is None else np.asarray(marginal_efficiency, dtype=float)
    rf = np.linspace(0.70, 1.00, 100) if regen_fraction is None else np.asarray(regen_fraction, dtype=float)
    me, rf = np.atleast_1d(me).ravel(), np.atleast_1d(rf).ravel()
    if not (np.all(np.isfinite(me)) and np.all((me > 0) & (me <= HARD_LIMITS["marginal_efficiency"][1]))):
        raise ParameterError("family grid: marginal efficiency values must be fractions in (0, 1]")
    if not (np.all(np.isfinite(rf)) and np.all((rf >= 0) & (rf <= 1))):
        raise ParameterError("family grid: regen fraction values must be fractions in [0, 1]")
    off, acc = problem.exact_linear(me[None, :], rf[None, :])
    off, acc = off[0], acc[0]
    me_ok = _within(me, "marginal_efficiency")[:, None]
    rf_ok = _within(rf, "regen_fraction")[None, :]
    plausible = me_ok & rf_ok & _within(off, "offset_w") & _within(acc, "accessory_w")
    return FitFamily(marginal_efficiency=me, regen_fraction=rf, offset_w=off, accessory_w=acc, plausible=plausible)


def _within(values, name):
    lo, hi = PLAUSIBLE_RANGES[name]
    return (values >= lo - 1e-9) & (values <= hi + 1e-9)
