"""Simulation: the one place that chains cycle, road load and powertrain.

``simulate`` runs one vehicle on one cycle and keeps the 1 Hz traces;
``simulate_batch`` runs many vehicles or parameter sets at once along array
axis 0; ``CycleSums`` reduces a vehicle's cycle to the few sums that the
cycle energy depends on, for fits and sweeps of thousands of parameter sets.

Per-phase energies (Eq. 3.18-3.20) are sums over the counted steps; with the
phase of every step fixed by the tractive power, the battery energy is

    E_bat = E_TR+/ME + ME·E_regen(RF, P_max) + offset·t_moving + P_accy·t_cyc

which is the same sum as the step-by-step Eq. (3.12)-(3.17), regrouped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from . import guards as _guards
from .cycles import Cycle
from .powertrain import PowertrainParams, battery_power_w
from .roadload import ROTATING_INERTIA_FACTOR, grade_force_n, phases, tractive_coefficients, tractive_power_w
from .units import J_PER_WH, M_PER_MI
from .vehicles import Vehicle

_EPS_J = 1e-9


@dataclass(frozen=True, kw_only=True)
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

    def summary(self) -> dict:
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


def _plain(value):
    """Plain float(s) for JSON; NaN (a per-mile value of a cycle with no distance) becomes None."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr) if np.isfinite(arr) else None
    return [float(x) if np.isfinite(x) else None for x in arr]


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
    """Per-phase energies for vehicles and parameters given as arrays.

    All inputs broadcast together to a shape ``S`` (scalars give scalars); a
    batch of vehicles or parameter sets is axis 0. Units as in
    :func:`~willans_core.roadload.tractive_power_w` and
    :class:`~willans_core.powertrain.PowertrainParams`.
    """
    coeffs = tractive_coefficients(mass_kg, a_n, b_n_per_mps, c_n_per_mps2, grade_pct)
    me = np.asarray(marginal_efficiency, dtype=float)
    off = np.asarray(offset_w, dtype=float)
    acc = np.asarray(accessory_w, dtype=float)
    rf = np.asarray(regen_fraction, dtype=float)
    pmax = np.asarray(max_regen_w, dtype=float)
    if coeffs.ndim == 1:  # one vehicle: one (N,) trace, parameters possibly batched
        p = coeffs @ cycle.kinematic_basis
        e_net, e_neg, t_brake, e_regen = _step_sums(cycle, p, cutoff_mps, rf, pmax)
    else:  # a vehicle batch: block by block, so the (rows, N) work array stays in cache
        e_net, e_neg, t_brake, e_regen = _blocked_step_sums(cycle, coeffs, cutoff_mps, rf, pmax)
    e_pos = e_net - e_neg
    t_propel = (cycle.duration_s - cycle.idle_s) - t_brake
    fields_ = {
        "propel_s": t_propel,
        "brake_s": t_brake,
        "tractive_propel_j": e_pos,
        "tractive_brake_j": e_neg,
        "tractive_regen_j": e_regen,
        "battery_propel_j": e_pos / me + (off + acc) * t_propel,
        "battery_brake_j": e_regen * me + (off + acc) * t_brake,
        "battery_idle_j": acc * cycle.idle_s,
        "regen_fraction": rf,
    }
    shape = () if coeffs.ndim == 1 and all(np.ndim(v) == 0 for v in fields_.values()) else None
    if shape is None:  # a batch: every field on the common shape, as read-only views
        shape = np.broadcast_shapes(*(np.shape(v) for v in fields_.values()))
        fields_ = {k: np.broadcast_to(v, shape) for k, v in fields_.items()}
    else:
        fields_ = {k: float(v) for k, v in fields_.items()}
    return Energies(distance_m=cycle.distance_m, duration_s=cycle.duration_s, idle_s=cycle.idle_s, **fields_)


def _step_sums(cycle: Cycle, p: np.ndarray, cutoff_mps, rf, pmax):
    """``E_TR,net, E_TR-, t_brake, E_regen`` from tractive power ``p`` (shape S + (N,), overwritten)."""
    weight = cycle.step_weight_s
    e_net = p @ weight
    np.minimum(p, 0.0, out=p)  # p is now the braking part P_TR- (0 elsewhere)
    cutoff = np.asarray(cutoff_mps, dtype=float)
    if cutoff.ndim == 0 or np.all(cutoff == cutoff.flat[0]):  # one cutoff for all: two matrix-vector sums
        cutoff_mps = float(cutoff.flat[0])
        active = None
        e_neg = p @ weight
        e_active = p @ cycle.cutoff_weights(cutoff_mps)
    else:
        active = cycle.step_speed_mps > np.asarray(cutoff_mps, dtype=float)[..., None]
        e_neg = p @ weight
        e_active = (p * active) @ weight
    if cycle.unit_weights and cycle.step_mask.all():
        t_brake = np.add.reduce(p < 0.0, axis=-1, dtype=np.int64).astype(float)
    else:
        t_brake = (p < 0.0) @ weight
    # E_regen = Σ max(RF·P_TR, -P_max)·Δt over regen-active braking steps, Eq. (3.14): linear in RF
    # unless the limit binds somewhere; only then is the clipped sum computed step by step.
    e_regen = rf * e_active
    if not (math.isinf(pmax) if pmax.ndim == 0 else np.all(np.isinf(pmax))):
        binds = rf * p.min(axis=-1) < -pmax  # the most negative braking step decides
        if np.any(binds):
            if active is None:
                active = cycle.step_speed_mps > float(cutoff_mps)
            rf_b = np.broadcast_to(rf, binds.shape)[..., None]
            pmax_b = np.broadcast_to(pmax, binds.shape)[..., None]
            clipped = (np.maximum(rf_b * p, -pmax_b) * active) @ weight
            e_regen = np.where(binds, clipped, e_regen)
    return e_net, e_neg, t_brake, e_regen


#: Elements per block of a vehicle batch: the (rows, N) work array stays in cache.
_BLOCK_ELEMENTS = 1 << 16


def _blocked_step_sums(cycle: Cycle, coeffs: np.ndarray, cutoff_mps, rf, pmax):
    """:func:`_step_sums` of a vehicle batch, a block of rows at a time.

    Same sums as one pass over the whole (S, N) array, but the tractive power
    is computed into one reused (rows, N) array, so the batch runs from cache
    instead of streaming several (S, N) temporaries through memory.
    """
    shape = np.broadcast_shapes(coeffs.shape[:-1], np.shape(cutoff_mps), rf.shape, pmax.shape)
    coeffs = np.broadcast_to(coeffs, shape + (4,)).reshape(-1, 4)
    cutoff = None if np.ndim(cutoff_mps) == 0 else np.broadcast_to(cutoff_mps, shape).reshape(-1)
    rf, pmax = (np.broadcast_to(x, shape).reshape(-1) for x in (rf, pmax))
    basis = cycle.kinematic_basis
    total, n = coeffs.shape[0], basis.shape[1]
    rows = max(1, min(total, _BLOCK_ELEMENTS // max(n, 1)))
    out = [np.empty(total) for _ in range(4)]
    work = np.empty((rows, n))
    for i in range(0, total, rows):
        j = min(total, i + rows)
        p = np.matmul(coeffs[i:j], basis, out=work[: j - i])
        block_cutoff = cutoff_mps if cutoff is None else cutoff[i:j]
        for dest, value in zip(out, _step_sums(cycle, p, block_cutoff, rf[i:j], pmax[i:j]), strict=True):
            dest[i:j] = value
    return tuple(x.reshape(shape) for x in out)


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


@dataclass(frozen=True, kw_only=True)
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

    def summary(self) -> dict:
        """JSON-ready summary: ids, parameters and the energies."""
        p = self.params
        return {
            "vehicle": self.vehicle.vehicle_id,
            "cycle": self.cycle.cycle_id,
            "params": params_to_public(p, self.grade_pct),
            **self.energies.summary(),
        }


def params_to_public(p: PowertrainParams, grade_pct: float = 0.0) -> dict:
    """Parameters under their public (CLI/JSON) names and units."""
    return {
        "marginal_efficiency": p.marginal_efficiency,
        "offset_w": p.offset_w,
        "accessory_w": p.accessory_w,
        "regen_fraction": p.regen_fraction,
        "cutoff_mph": p.cutoff_mph,
        "max_regen_kw": None if math.isinf(p.max_regen_w) else p.max_regen_w / 1000.0,
        "grade_pct": grade_pct,
    }


def simulate(
    vehicle: Vehicle,
    cycle: Cycle,
    params: PowertrainParams | None = None,
    *,
    grade_pct: float = 0.0,
) -> SimulationResult:
    """Simulate one vehicle on one cycle (parameters default to its preset)."""
    _guards.check_simulation_args(vehicle, cycle, params, grade_pct)
    params = vehicle.preset if params is None else params
    a_n, b, c = vehicle.road_load_si
    energies = simulate_arrays(
        cycle,
        mass_kg=vehicle.test_mass_kg,
        a_n=a_n,
        b_n_per_mps=b,
        c_n_per_mps2=c,
        grade_pct=grade_pct,
        **params.as_dict(),
    )
    return SimulationResult(vehicle=vehicle, cycle=cycle, params=params, grade_pct=grade_pct, energies=energies)


@dataclass(frozen=True, kw_only=True)
class CycleSums:
    """The sums a cycle's battery energy depends on, for fast fits and sweeps.

    For fixed vehicle, cycle, grade and cutoff the phase of every step is
    fixed, so the battery energy is exactly

        E_bat = E_TR+/ME + ME·E_regen(RF, P_max) + offset·t_moving + P_accy·t_cyc

    with ``E_regen = Σ max(RF·P_TR, -P_max)·Δt`` over the braking steps above
    the cutoff. Those steps' ``P_TR·Δt`` are kept sorted, so the power limit
    is applied exactly. Vehicles may be batched along axis 0 (ragged
    braking sets are padded with zeros, which add nothing).
    """

    duration_s: float
    distance_m: float
    idle_s: float
    tractive_propel_j: np.ndarray
    tractive_brake_j: np.ndarray
    regen_power_w: np.ndarray  # shape S + (M,): P_TR of regen-active steps, ascending (most negative first)
    regen_weight_s: np.ndarray  # matching Δt
    regen_cum_pw: np.ndarray  # S + (M+1,): cumulative Σ P·Δt, from the most negative
    regen_cum_w: np.ndarray  # S + (M+1,): cumulative Σ Δt

    @property
    def moving_s(self) -> float:
        """Time moving in the counted steps [s]."""
        return self.duration_s - self.idle_s

    @property
    def beta(self) -> float:
        """Share of time moving, Eq. (4.5)."""
        return self.moving_s / self.duration_s

    @property
    def regen_active_brake_j(self) -> np.ndarray:
        """``Σ P_TR·Δt`` over the regen-active braking steps [J] (no RF, no limit)."""
        return self.regen_cum_pw[..., -1]

    def regen_j(self, regen_fraction, max_regen_w=math.inf):
        """``E_regen`` [J] for arrays of RF and P_max (broadcast against axis S)."""
        rf = np.asarray(regen_fraction, dtype=float)
        pmax = np.asarray(max_regen_w, dtype=float)
        total = self.regen_active_brake_j
        if np.all(np.isinf(pmax)):
            return rf * total
        with np.errstate(divide="ignore", over="ignore"):
            threshold = np.where(rf > 0, -pmax / np.where(rf > 0, rf, 1.0), -np.inf)
        p = self.regen_power_w
        if p.ndim == 1:
            k = np.searchsorted(p, threshold, side="right")
            cum_pw = self.regen_cum_pw[k]
            cum_w = self.regen_cum_w[k]
        else:
            threshold = np.broadcast_to(threshold, p.shape[:-1])
            k = (p <= threshold[..., None]).sum(axis=-1)
            cum_pw = np.take_along_axis(self.regen_cum_pw, k[..., None], axis=-1)[..., 0]
            cum_w = np.take_along_axis(self.regen_cum_w, k[..., None], axis=-1)[..., 0]
        return rf * (total - cum_pw) - np.where(np.isinf(pmax), 0.0, pmax) * cum_w

    def battery_j(self, marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w=math.inf):
        """Net battery energy [J] for arrays of parameters (exact, see class doc)."""
        me = np.asarray(marginal_efficiency, dtype=float)
        return (
            self.tractive_propel_j / me
            + me * self.regen_j(regen_fraction, max_regen_w)
            + np.asarray(offset_w, dtype=float) * self.moving_s
            + np.asarray(accessory_w, dtype=float) * self.duration_s
        )

    def battery_kw(self, marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w=math.inf):
        """Cycle-average net battery power [kW]."""
        return self.battery_j(marginal_efficiency, offset_w, accessory_w, regen_fraction, max_regen_w) / (
            self.duration_s * 1000.0
        )

    @property
    def tractive_kw(self):
        """Cycle-average net tractive power [kW]."""
        return (self.tractive_propel_j + self.tractive_brake_j) / (self.duration_s * 1000.0)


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

    ``cutoff_mps`` is a scalar: the regen-active set depends on it.
    """
    weight = cycle.step_weight_s
    p_tr = tractive_power_w(
        cycle, mass_kg=mass_kg, a_n=a_n, b_n_per_mps=b_n_per_mps, c_n_per_mps2=c_n_per_mps2, grade_pct=grade_pct
    )
    brake = p_tr < 0.0
    p_neg = np.where(brake, p_tr, 0.0)
    e_neg = p_neg @ weight
    e_pos = p_tr @ weight - e_neg
    active = (cycle.step_speed_mps > float(cutoff_mps)) & (weight > 0)
    p_active = np.where(active, p_neg, 0.0)
    order = np.argsort(p_active, axis=-1, kind="stable")
    p_sorted = np.take_along_axis(p_active, order, axis=-1)
    w_sorted = np.broadcast_to(weight, p_active.shape)
    w_sorted = np.take_along_axis(w_sorted, order, axis=-1) * (p_sorted < 0)
    zeros = np.zeros(p_sorted.shape[:-1] + (1,))
    return CycleSums(
        duration_s=cycle.duration_s,
        distance_m=cycle.distance_m,
        idle_s=cycle.idle_s,
        tractive_propel_j=e_pos,
        tractive_brake_j=e_neg,
        regen_power_w=p_sorted,
        regen_weight_s=w_sorted,
        regen_cum_pw=np.concatenate([zeros, np.cumsum(p_sorted * w_sorted, axis=-1)], axis=-1),
        regen_cum_w=np.concatenate([zeros, np.cumsum(w_sorted, axis=-1)], axis=-1),
    )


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
