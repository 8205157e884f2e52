"""Simulation: the one place that chains cycle, road load and powertrain.

One energy engine: :class:`CycleSums` reduces a vehicle's cycle to the few
sums the cycle energies depend on, and every energy in the product comes from
them: ``simulate`` (one vehicle, one cycle, with the 1 Hz traces on demand),
``simulate_batch``/``simulate_arrays`` (vehicles or parameter sets along array
axis 0), sweeps, fits and energy flows. The per-step kernel
:func:`~willans_core.powertrain.battery_power_w` is the documented reference
that produces the traces; tests check the engine against it.

Per-phase energies (Eq. 3.18-3.20) are sums over the counted steps; with the
phase of every step fixed by the tractive power, the battery energy is

    E_bat = E_TR+/ME + ME·E_regen(RF, P_max) + offset·t_moving + P_accy·t_cyc

which is the same sum as the step-by-step Eq. (3.12)-(3.17), regrouped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np

from . import guards as _guards
from .cycles import Cycle
from .powertrain import PowertrainParams, battery_power_w
from .roadload import ROTATING_INERTIA_FACTOR, grade_force_n, phases, tractive_coefficients, tractive_power_w
from .units import J_PER_WH, M_PER_MI
from .vehicles import Vehicle

_EPS_J = 1e-9


@dataclass(frozen=True, kw_only=True, eq=False)
class Energies:
    """Per-phase energies of one run (Table 4.4 layout), scalar or batched.

    Every energy is in joules over the counted steps; a batch has arrays of
    shape ``S`` (vehicles or parameter sets along axis 0). Tractive braking
    energy is negative; battery energy is positive when discharging.
    """

    distance_m: float
    duration_s: float
    idle_s: float
    propel_s: np.ndarray
    brake_s: np.ndarray
    tractive_propel_j: np.ndarray
    tractive_brake_j: np.ndarray
    tractive_regen_j: np.ndarray
    battery_propel_j: np.ndarray
    battery_brake_j: np.ndarray
    battery_idle_j: np.ndarray
    propel_loss_j: np.ndarray  # E_TR+·(1/ME - 1) + offset·t_propel: motor and inverter losses while propelling
    brake_offset_j: np.ndarray  # offset·t_brake: the offset drawn while braking
    accessory_j: np.ndarray  # P_accy·t_cyc
    regen_loss_j: np.ndarray  # |E_regen|·(1 - ME): losses on the way back to the battery
    regen_fraction: np.ndarray

    def __post_init__(self):
        if isinstance(self.battery_propel_j, float):  # a single run holds plain floats
            return
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and value.flags.writeable:
                value.setflags(write=False)

    @property
    def distance_mi(self) -> float:
        """Distance [mi]."""
        return self.distance_m / M_PER_MI

    @property
    def tractive_net_j(self):
        """Net tractive energy ``E_TR+ + E_TR-`` [J], Eq. (3.9)."""
        return self.tractive_propel_j + self.tractive_brake_j

    @property
    def battery_net_j(self):
        """Net battery energy ``E_bat+ + E_bat- + E_bat,idle`` [J], Eq. (3.20)."""
        return self.battery_propel_j + self.battery_brake_j + self.battery_idle_j

    def _per_mi(self, energy_j):
        """Energy per mile [Wh/mi]; NaN for a cycle that covers no distance (undefined)."""
        if self.distance_m <= 0.0:
            return np.full(np.shape(energy_j), np.nan) if np.ndim(energy_j) else math.nan
        return energy_j / J_PER_WH / self.distance_mi

    @property
    def tractive_wh_per_mi(self) -> dict:
        """Tractive energy per mile [Wh/mi]: propel, brake, regen, net."""
        return {
            "propel": self._per_mi(self.tractive_propel_j),
            "brake": self._per_mi(self.tractive_brake_j),
            "regen": self._per_mi(self.tractive_regen_j),
            "net": self._per_mi(self.tractive_net_j),
        }

    @property
    def battery_wh_per_mi(self) -> dict:
        """Battery energy per mile [Wh/mi]: propel, brake, idle, net."""
        return {
            "propel": self._per_mi(self.battery_propel_j),
            "brake": self._per_mi(self.battery_brake_j),
            "idle": self._per_mi(self.battery_idle_j),
            "net": self._per_mi(self.battery_net_j),
        }

    @property
    def battery_net_wh_per_mi(self):
        """Net battery energy per mile [Wh/mi]."""
        return self._per_mi(self.battery_net_j)

    @property
    def tractive_kw_cycle_avg(self):
        """Cycle-average net tractive power ``E_TR,net / t_cyc`` [kW], Eq. (3.25)."""
        return self.tractive_net_j / self.duration_s / 1000.0

    @property
    def battery_kw_cycle_avg(self):
        """Cycle-average net battery power [kW], Eq. (3.24)."""
        return self.battery_net_j / self.duration_s / 1000.0

    @property
    def alpha(self):
        """Share of braking tractive energy in steps with regen active, Eq. (4.4).

        ``α = E_regen / (RF·E_TR-)``; 1 where there is no braking energy.
        """
        denom = self.regen_fraction * self.tractive_brake_j
        with np.errstate(divide="ignore", invalid="ignore"):
            alpha = np.where(np.abs(denom) > _EPS_J, self.tractive_regen_j / np.where(denom == 0, 1.0, denom), 1.0)
        return alpha if alpha.ndim else float(alpha)

    @property
    def beta(self) -> float:
        """Share of the cycle spent moving ``(t_cyc - t_idle) / t_cyc``, Eq. (4.5)."""
        return (self.duration_s - self.idle_s) / self.duration_s

    def to_dict(self) -> dict:
        """Plain-number summary (the CLI's ``simulate`` JSON, less ids and params)."""
        return {
            "distance_mi": _plain(self.distance_mi),
            "duration_s": _plain(self.duration_s),
            "idle_s": _plain(self.idle_s),
            "propel_s": _plain(self.propel_s),
            "brake_s": _plain(self.brake_s),
            "tractive_wh_per_mi": {k: _plain(v) for k, v in self.tractive_wh_per_mi.items()},
            "battery_wh_per_mi": {k: _plain(v) for k, v in self.battery_wh_per_mi.items()},
            "tractive_kw_cycle_avg": _plain(self.tractive_kw_cycle_avg),
            "battery_kw_cycle_avg": _plain(self.battery_kw_cycle_avg),
            "alpha": _plain(self.alpha),
            "beta": _plain(self.beta),
        }


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _plain(value):
    """Plain float(s) for JSON; NaN (a per-mile value of a cycle with no distance) becomes None."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr) if np.isfinite(arr) else None
    return [float(x) if np.isfinite(x) else None for x in arr]


#: Elements per block of a vehicle batch: the (rows, N) work array stays in cache.
_BLOCK_ELEMENTS = 1 << 16


@dataclass(frozen=True, kw_only=True, eq=False)
class CycleSums:
    """The energy engine: the sums a cycle's energies depend on (sufficient statistics).

    For a fixed vehicle, cycle, grade and cutoff the phase of every step is
    fixed by its tractive power, so the per-step Eq. (3.12)-(3.17) summed over
    the counted steps regroup exactly into

        E_bat = E_TR+/ME + ME·E_regen(RF, P_max) + offset·t_moving + P_accy·t_cyc

    with ``E_regen = Σ max(RF·P_TR, -P_max)·Δt`` over the braking steps above
    the cutoff, Eq. (3.14). Without a binding limit ``E_regen = RF·E_TR,active``
    (linear in RF). When ``RF·P_peak < -P_max`` somewhere, the regen-active
    braking steps, kept sorted with their prefix sums (built on first need),
    give the clipped sum exactly. ``simulate``, batches, sweeps, fits and
    energy flows all evaluate these sums; :func:`~willans_core.powertrain.battery_power_w`
    is the per-step reference that produces traces.

    Vehicles may be batched along axis 0 (shape ``S``); ``cutoff_mps`` is a
    scalar or has shape ``S``.
    """

    duration_s: float
    distance_m: float
    idle_s: float
    cutoff_mps: float | np.ndarray
    # Shape S for a batch; plain floats for one vehicle.
    brake_s: np.ndarray | float  # time braking [s]
    tractive_propel_j: np.ndarray | float  # E_TR+ [J]
    tractive_brake_j: np.ndarray | float  # E_TR- [J] (negative)
    regen_active_brake_j: np.ndarray | float  # Σ P_TR·Δt over regen-active braking steps [J]
    brake_peak_w: np.ndarray | float = 0.0  # most negative braking P_TR [W] (0 with none)
    cycle: Cycle = field(repr=False)
    coefficients: np.ndarray = field(repr=False)  # S + (4,): P_TR = coefficients @ cycle.kinematic_basis

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape ``S`` (``()`` for one vehicle)."""
        return np.shape(self.tractive_propel_j)

    @property
    def moving_s(self) -> float:
        """Time moving in the counted steps [s]."""
        return self.duration_s - self.idle_s

    @property
    def propel_s(self):
        """Time propelling [s]."""
        return self.moving_s - self.brake_s

    @property
    def beta(self) -> float:
        """Share of time moving, Eq. (4.5)."""
        return self.moving_s / self.duration_s

    @property
    def tractive_kw(self):
        """Cycle-average net tractive power [kW], Eq. (3.25)."""
        return (self.tractive_propel_j + self.tractive_brake_j) / (self.duration_s * 1000.0)

    def take(self, rows) -> CycleSums:
        """The sums of a subset of a vehicle batch (indices along axis 0), keeping what is already built."""
        rows = np.asarray(rows)
        cut = self.cutoff_mps[rows] if isinstance(self.cutoff_mps, np.ndarray) else self.cutoff_mps
        sub = CycleSums(
            duration_s=self.duration_s,
            distance_m=self.distance_m,
            idle_s=self.idle_s,
            cutoff_mps=cut,
            brake_s=np.asarray(self.brake_s)[rows],
            tractive_propel_j=np.asarray(self.tractive_propel_j)[rows],
            tractive_brake_j=np.asarray(self.tractive_brake_j)[rows],
            regen_active_brake_j=np.asarray(self.regen_active_brake_j)[rows],
            brake_peak_w=np.asarray(self.brake_peak_w)[rows],
            cycle=self.cycle,
            coefficients=self.coefficients[rows],
        )
        cache = self.__dict__
        if "_sorted" in cache:
            sub.__dict__["_sorted"] = tuple(x[rows] for x in cache["_sorted"])
        return sub

    def _active_brake_power_w(self, row: int | None = None) -> np.ndarray:
        """``P_TR`` of the regen-active braking steps, 0 elsewhere: shape S + (N,), or (N,) for one flat ``row``."""
        cycle = self.cycle
        coeffs, cutoff = self.coefficients, np.asarray(self.cutoff_mps, dtype=float)
        if row is not None:
            coeffs = np.asarray(coeffs).reshape(-1, 4)[row]
            cutoff = cutoff if cutoff.ndim == 0 else cutoff.reshape(-1)[row]
        p = np.minimum(coeffs @ cycle.kinematic_basis, 0.0)
        active = (cycle.step_speed_mps > cutoff[..., None]) & (cycle.step_weight_s > 0)
        return np.where(active, p, 0.0)

    @property
    def regen_peak_w(self):
        """Most negative braking power [W] (0 with none), found with the other sums.

        A limit can bind only where ``RF·P_peak < -P_max`` (conservative: it counts braking steps
        below the cutoff too; the exact clipped sum then decides).
        """
        return self.brake_peak_w

    @cached_property
    def _sorted(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return _sorted_regen(self._active_brake_power_w(), self.cycle.step_weight_s)

    def _row_sorted(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sorted regen-active braking powers and prefix sums of vehicle ``j`` (flat) of a batch, cached per row."""
        if "_sorted" in self.__dict__:
            p, _, cum_pw, cum_w = (x.reshape(-1, x.shape[-1]) for x in self.__dict__["_sorted"])
            return p[j], cum_pw[j], cum_w[j]
        cache = self.__dict__.setdefault("_rows_sorted", {})
        if j not in cache:
            p_sorted, _, cum_pw, cum_w = _sorted_regen(self._active_brake_power_w(j), self.cycle.step_weight_s)
            cache[j] = (p_sorted, cum_pw, cum_w)
        return cache[j]

    @property
    def regen_power_w(self) -> np.ndarray:
        """S + (N,): ``P_TR`` of the regen-active braking steps, ascending (most negative first; zeros pad)."""
        return self._sorted[0]

    @property
    def regen_weight_s(self) -> np.ndarray:
        """S + (N,): the matching Δt (0 for padding)."""
        return self._sorted[1]

    @property
    def regen_cum_pw(self) -> np.ndarray:
        """S + (N+1,): cumulative ``Σ P·Δt`` from the most negative step [J]."""
        return self._sorted[2]

    @property
    def regen_cum_w(self) -> np.ndarray:
        """S + (N+1,): cumulative ``Σ Δt`` from the most negative step [s]."""
        return self._sorted[3]

    def regen_j(self, regen_fraction, max_regen_w=math.inf):
        """``E_regen`` [J] (zero or negative), Eq. (3.14), exact with a power limit.

        ``regen_fraction`` and ``max_regen_w`` broadcast against the batch shape
        ``S`` by NumPy's rules (trailing axes), so a grid of RF values for one
        vehicle is any shape, and for a batch of vehicles it ends in ``S``.
        """
        if not self.shape and isinstance(regen_fraction, float) and isinstance(max_regen_w, (float, int)):
            linear_one = regen_fraction * float(self.regen_active_brake_j)  # one vehicle, one value: floats
            if math.isinf(max_regen_w) or not regen_fraction * float(self.brake_peak_w) < -max_regen_w:
                return linear_one
        rf = np.asarray(regen_fraction, dtype=float)
        pmax = np.asarray(max_regen_w, dtype=float)
        total = self.regen_active_brake_j
        linear = rf * total
        if np.all(np.isinf(pmax)):
            return linear
        binds = rf * self.regen_peak_w < -pmax
        if not np.any(binds):
            return linear
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            threshold = np.where(rf > 0, -pmax / np.where(rf > 0, rf, 1.0), -np.inf)  # steps below are clipped
        shape = np.broadcast_shapes(rf.shape, pmax.shape, np.shape(total))
        threshold = np.broadcast_to(threshold, shape)
        if len(self.shape) == 0:
            p, _, cum_pw_all, cum_w_all = self._sorted
            k = np.searchsorted(p, threshold, side="right")
            cum_pw, cum_w = cum_pw_all[k], cum_w_all[k]
        else:  # a vehicle batch along the trailing axes: sorted steps only for the vehicles where a limit binds
            n_s = int(np.prod(self.shape))
            thr = threshold.reshape(-1, n_s)
            bind_rows = np.flatnonzero(np.broadcast_to(binds, shape).reshape(-1, n_s).any(axis=0))
            cum_pw2, cum_w2 = np.zeros(thr.shape), np.zeros(thr.shape)
            for j in bind_rows.tolist():
                p_j, cpw_j, cw_j = self._row_sorted(j)
                k = np.searchsorted(p_j, thr[:, j], side="right")
                cum_pw2[:, j], cum_w2[:, j] = cpw_j[k], cw_j[k]
            cum_pw, cum_w = cum_pw2.reshape(shape), cum_w2.reshape(shape)
        clipped = rf * (total - cum_pw) - np.where(np.isinf(pmax), 0.0, pmax) * cum_w
        return np.where(binds, clipped, linear)

    def battery_j(self, marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w=math.inf):
        """Net battery energy [J] for arrays of parameters, Eq. (3.20) (exact, see the class doc)."""
        me = np.asarray(marginal_efficiency, dtype=float)
        return (
            self.tractive_propel_j / me
            + me * self.regen_j(regen_fraction, max_regen_w)
            + np.asarray(offset_w, dtype=float) * self.moving_s
            + np.asarray(accessory_w, dtype=float) * self.duration_s
        )

    def battery_kw(self, marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w=math.inf):
        """Cycle-average net battery power [kW], Eq. (3.24)."""
        return self.battery_j(marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w) / (
            self.duration_s * 1000.0
        )

    def energies(
        self, *, marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w=math.inf, **_ignored
    ) -> Energies:
        """Per-phase energies (Table 4.4 layout) for parameters given as scalars or arrays.

        ``cutoff_mps`` (in ``_ignored``, from ``PowertrainParams.as_dict()``) is the
        one these sums were built with.
        """
        scalars = (marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w)
        me: Any
        off: Any
        acc: Any
        rf: Any
        if not self.shape and all(isinstance(x, (float, int)) for x in scalars):  # one vehicle, one set: floats
            me, off, acc, rf = (float(x) for x in scalars[:4])
        else:
            me, off, acc, rf = (np.asarray(x, dtype=float) for x in scalars[:4])
        e_pos, e_neg = self.tractive_propel_j, self.tractive_brake_j
        e_regen = self.regen_j(rf, max_regen_w)
        t_brake = self.brake_s
        t_propel = self.moving_s - t_brake
        fields_ = {
            "propel_s": t_propel,
            "brake_s": t_brake,
            "tractive_propel_j": e_pos,
            "tractive_brake_j": e_neg,
            "tractive_regen_j": e_regen,
            "battery_propel_j": e_pos / me + (off + acc) * t_propel,  # Eq. (3.12)-(3.13)
            "battery_brake_j": e_regen * me + (off + acc) * t_brake,  # Eq. (3.15)-(3.16)
            "battery_idle_j": acc * self.idle_s,  # Eq. (3.17)
            "propel_loss_j": e_pos * (1.0 / me - 1.0) + off * t_propel,
            "brake_offset_j": off * t_brake,
            "accessory_j": acc * self.duration_s,
            "regen_loss_j": -e_regen * (1.0 - me),
            "regen_fraction": rf,
        }
        if all(isinstance(v, float) for v in fields_.values()):
            pass  # plain floats already
        elif all(np.ndim(v) == 0 for v in fields_.values()):
            fields_ = {k: float(v) for k, v in fields_.items()}
        else:  # a batch: every field on the common shape, as read-only views
            shape = np.broadcast_shapes(*(np.shape(v) for v in fields_.values()))
            fields_ = {k: np.broadcast_to(v, shape) for k, v in fields_.items()}
        return Energies(distance_m=self.distance_m, duration_s=self.duration_s, idle_s=self.idle_s, **fields_)


def _sorted_regen(p_active: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sort the regen-active braking powers for the exact power limit.

    Returns the powers sorted ascending along the last axis, their Δt, and the prefix sums
    ``Σ P·Δt`` and ``Σ Δt`` from the most negative (with a leading 0).
    """
    order = np.argsort(p_active, axis=-1, kind="stable")
    p_sorted = np.take_along_axis(p_active, order, axis=-1)
    w = np.broadcast_to(weight, p_active.shape)
    w_sorted = np.take_along_axis(w, order, axis=-1) * (p_sorted < 0)
    zeros = np.zeros(p_sorted.shape[:-1] + (1,))
    cum_pw = np.concatenate([zeros, np.cumsum(p_sorted * w_sorted, axis=-1)], axis=-1)
    cum_w = np.concatenate([zeros, np.cumsum(w_sorted, axis=-1)], axis=-1)
    return _readonly(p_sorted), _readonly(w_sorted), _readonly(cum_pw), _readonly(cum_w)


def cycle_sums(
    cycle: Cycle,
    *,
    mass_kg,
    a_n,
    b_n_per_mps,
    c_n_per_mps2,
    cutoff_mps,
    grade_pct=0.0,
) -> CycleSums:
    """Reduce a cycle to :class:`CycleSums` for one vehicle or a batch (axis 0).

    Inputs broadcast together to the batch shape ``S``; ``cutoff_mps`` is a
    scalar or has that shape. A batch is reduced block by block, so the
    (rows, N) tractive power stays in cache.
    """
    coeffs = tractive_coefficients(mass_kg, a_n, b_n_per_mps, c_n_per_mps2, grade_pct)
    cutoff = np.asarray(cutoff_mps, dtype=float)
    if coeffs.ndim == 1 and cutoff.ndim == 0:
        p = coeffs @ cycle.kinematic_basis
        sums = [float(x) for x in _step_sums(cycle, p, float(cutoff))]
    else:
        shape = np.broadcast_shapes(coeffs.shape[:-1], cutoff.shape)
        coeffs = np.broadcast_to(coeffs, shape + (4,))
        if cutoff.ndim:
            cutoff = np.broadcast_to(cutoff, shape)
        sums = [x.reshape(shape) for x in _blocked_step_sums(cycle, coeffs.reshape(-1, 4), cutoff.reshape(-1))]
    e_net, e_neg, t_brake, e_active, peak = sums
    return CycleSums(
        duration_s=cycle.duration_s,
        distance_m=cycle.distance_m,
        idle_s=cycle.idle_s,
        cutoff_mps=float(cutoff) if cutoff.ndim == 0 else _readonly(np.array(cutoff)),
        brake_s=t_brake,
        tractive_propel_j=e_net - e_neg,
        tractive_brake_j=e_neg,
        regen_active_brake_j=e_active,
        brake_peak_w=peak,
        cycle=cycle,
        coefficients=_readonly(np.array(coeffs)),
    )


def _step_sums(cycle: Cycle, p: np.ndarray, cutoff_mps):
    """``E_TR,net, E_TR-, t_brake, E_TR,active`` and the most negative braking power from tractive power ``p`` (shape R + (N,), overwritten).

    ``cutoff_mps`` is a float or has shape R.
    """
    weight = cycle.step_weight_s
    e_net = p @ weight
    np.minimum(p, 0.0, out=p)  # p is now the braking part P_TR- (0 elsewhere)
    e_neg = p @ weight
    cutoff = np.asarray(cutoff_mps, dtype=float)
    if cutoff.ndim == 0 or np.all(cutoff == cutoff.flat[0]):  # one cutoff for all: a matrix-vector sum
        e_active = p @ cycle.cutoff_weights(float(cutoff.flat[0]))
    else:
        e_active = (p * (cycle.step_speed_mps > cutoff[..., None])) @ weight
    if cycle.unit_weights and cycle.step_mask.all():
        t_brake = np.add.reduce(p < 0.0, axis=-1, dtype=np.int64).astype(float)
    else:
        t_brake = (p < 0.0) @ weight
    return e_net, e_neg, t_brake, e_active, p.min(axis=-1)


def _blocked_step_sums(cycle: Cycle, coeffs: np.ndarray, cutoff: np.ndarray):
    """:func:`_step_sums` of a vehicle batch (coeffs (R, 4)), a block of rows at a time."""
    basis = cycle.kinematic_basis
    total, n = coeffs.shape[0], basis.shape[1]
    rows = max(1, min(total, _BLOCK_ELEMENTS // max(n, 1)))
    out = [np.empty(total) for _ in range(5)]
    work = np.empty((rows, n))
    for i in range(0, total, rows):
        j = min(total, i + rows)
        p = np.matmul(coeffs[i:j], basis, out=work[: j - i])
        block_cutoff = cutoff if cutoff.ndim == 0 or cutoff.size == 1 else cutoff[i:j]
        for dest, value in zip(out, _step_sums(cycle, p, block_cutoff), strict=True):
            dest[i:j] = value
    return out


def simulate_arrays(
    cycle: Cycle,
    *,
    mass_kg,
    a_n,
    b_n_per_mps,
    c_n_per_mps2,
    marginal_efficiency,
    offset_w,
    accessory_w,
    regen_fraction,
    cutoff_mps,
    max_regen_w,
    grade_pct=0.0,
) -> Energies:
    """Per-phase energies for vehicles and parameters given as arrays (through :class:`CycleSums`).

    Vehicle inputs and ``cutoff_mps`` broadcast to the batch shape ``S`` (axis 0
    is the batch); the other parameters broadcast against it by NumPy's rules.
    Units as in :func:`~willans_core.roadload.tractive_power_w` and
    :class:`~willans_core.powertrain.PowertrainParams`.
    """
    sums = cycle_sums(
        cycle,
        mass_kg=mass_kg,
        a_n=a_n,
        b_n_per_mps=b_n_per_mps,
        c_n_per_mps2=c_n_per_mps2,
        cutoff_mps=cutoff_mps,
        grade_pct=grade_pct,
    )
    return sums.energies(
        marginal_efficiency=marginal_efficiency,
        offset_w=offset_w,
        accessory_w=accessory_w,
        regen_fraction=regen_fraction,
        max_regen_w=max_regen_w,
    )


def vehicle_arrays(vehicles: Sequence[Vehicle]) -> dict[str, np.ndarray]:
    """Stack vehicles' mass and SI road load into arrays along axis 0."""
    road = np.array([v.road_load_si for v in vehicles], dtype=float).reshape(-1, 3)
    return {
        "mass_kg": np.array([v.test_mass_kg for v in vehicles], dtype=float),
        "a_n": road[:, 0],
        "b_n_per_mps": road[:, 1],
        "c_n_per_mps2": road[:, 2],
    }


def params_arrays(params: Sequence[PowertrainParams]) -> dict[str, np.ndarray]:
    """Stack parameter sets into arrays along axis 0."""
    return {f.name: np.array([getattr(p, f.name) for p in params], dtype=float) for f in fields(PowertrainParams)}


def simulate_batch(
    vehicles: Sequence[Vehicle],
    cycle: Cycle,
    params: Sequence[PowertrainParams] | PowertrainParams | None = None,
    *,
    grade_pct=0.0,
) -> Energies:
    """Simulate many vehicles (axis 0) on one cycle in one vectorised pass.

    ``params`` is one set for all, one set per vehicle, or None for each
    vehicle's preset. Equal to calling :func:`simulate` for each vehicle.
    """
    if params is None:
        params = [v.preset for v in vehicles]
    elif isinstance(params, PowertrainParams):
        params = [params] * len(vehicles)
    if len(params) != len(vehicles):
        raise ValueError(
            f"{len(params)} parameter sets for {len(vehicles)} vehicles; give one per vehicle or one for all"
        )
    return simulate_arrays(cycle, **vehicle_arrays(vehicles), **params_arrays(params), grade_pct=grade_pct)


@dataclass(frozen=True, kw_only=True, eq=False)
class SimulationResult:
    """One vehicle on one cycle: energies, and the 1 Hz traces on demand."""

    vehicle: Vehicle
    cycle: Cycle
    params: PowertrainParams
    grade_pct: float
    energies: Energies

    @cached_property
    def traces(self) -> dict[str, np.ndarray]:
        """Per-step traces over the whole cycle, shape (N,).

        ``time_s`` (step end), ``speed_mps`` (step speed), ``accel_mps2``,
        ``p_tractive_w``, ``p_regen_w`` (wheel power routed to the motor, ≤ 0),
        ``p_battery_w`` (positive discharging), ``phase`` (0 idle, 1 propel,
        2 brake) and ``counted`` (step belongs to this cycle or part).
        """
        a_n, b, c = self.vehicle.road_load_si
        p_tr = tractive_power_w(
            self.cycle,
            mass_kg=self.vehicle.test_mass_kg,
            a_n=a_n,
            b_n_per_mps=b,
            c_n_per_mps2=c,
            grade_pct=self.grade_pct,
        )
        p_bat, p_regen = battery_power_w(
            p_tr,
            self.cycle.step_speed_mps,
            self.cycle.moving,
            **self.params.as_dict(),
        )
        out = {
            "time_s": self.cycle.time_s[1:],
            "speed_mps": self.cycle.step_speed_mps,
            "accel_mps2": self.cycle.step_accel_mps2,
            "p_tractive_w": p_tr,
            "p_regen_w": p_regen,
            "p_battery_w": p_bat,
            "phase": phases(self.cycle, p_tr),
            "counted": self.cycle.step_mask,
        }
        for arr in out.values():
            arr.setflags(write=False)
        return out

    def to_dict(self) -> dict:
        """JSON-ready summary: ids, parameters and the energies."""
        p = self.params
        return {
            "vehicle": self.vehicle.vehicle_id,
            "cycle": self.cycle.cycle_id,
            "params": params_to_public(p, self.grade_pct),
            **self.energies.to_dict(),
        }


def params_to_public(p: PowertrainParams, grade_pct: float = 0.0) -> dict:
    """Parameters under their public (CLI/JSON) names and units, with the grade."""
    return {**p.to_dict(), "grade_pct": grade_pct}


def simulate(
    vehicle: Vehicle,
    cycle: Cycle,
    params: PowertrainParams | None = None,
    *,
    grade_pct: float = 0.0,
) -> SimulationResult:
    """Simulate one vehicle on one cycle with the bi-directional Willans line.

    Every step of the cycle is propel, brake or idle by its tractive power (Eq. 3.2-3.7). Propel
    draws ``P_TR/ME + offset`` from the battery, a braking step above the cutoff returns
    ``RF·P_TR·ME`` (clipped at the regen power limit), and the accessory load is drawn in every
    second (Eq. 3.12-3.20). The result holds the energies per phase; the 1 Hz traces are built
    when first read.

    Parameters
    ----------
    vehicle : Vehicle
        Test mass and road-load coefficients (EPA's A, B, C).
    cycle : Cycle
        The drive cycle (a built-in one from :func:`~willans_core.cycles.load_cycle` or an upload).
    params : PowertrainParams, optional
        ME, offset, accessory load, RF, cutoff and regen power limit; defaults to the vehicle's
        preset (the thesis's Table 4.6 values for a thesis vehicle).
    grade_pct : float
        Road grade [%] (rise over run × 100) on every step; 0 is the flat road EPA's tests use.

    Returns
    -------
    SimulationResult
        ``energies`` (per-phase tractive and battery energy, per mile and cycle-average power) and
        ``traces`` (per-second arrays, built on first access).

    Raises
    ------
    ParameterError
        If an argument is of the wrong type or out of its range.
    """
    _guards.check_simulation_args(vehicle, cycle, params, grade_pct)
    params = vehicle.preset if params is None else params
    sums = vehicle_cycle_sums(vehicle, cycle, cutoff_mps=params.cutoff_mps, grade_pct=grade_pct)
    energies = sums.energies(**params.as_dict())
    return SimulationResult(vehicle=vehicle, cycle=cycle, params=params, grade_pct=grade_pct, energies=energies)


def vehicle_cycle_sums(vehicle: Vehicle, cycle: Cycle, *, cutoff_mps: float, grade_pct: float = 0.0) -> CycleSums:
    """:func:`cycle_sums` for one vehicle."""
    a_n, b, c = vehicle.road_load_si
    return cycle_sums(
        cycle,
        mass_kg=vehicle.test_mass_kg,
        a_n=a_n,
        b_n_per_mps=b,
        c_n_per_mps2=c,
        cutoff_mps=cutoff_mps,
        grade_pct=grade_pct,
    )


__all__ = [
    "ROTATING_INERTIA_FACTOR",
    "CycleSums",
    "Energies",
    "SimulationResult",
    "cycle_sums",
    "grade_force_n",
    "params_arrays",
    "simulate",
    "simulate_arrays",
    "simulate_batch",
    "vehicle_arrays",
    "vehicle_cycle_sums",
]
