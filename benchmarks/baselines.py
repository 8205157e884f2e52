"""Plain per-step numpy implementations of the model, the yardstick that bench.py's ratios divide by.

Each function is the obvious way to write the thesis's 1 Hz backward model (Eq. 3.2-3.17) without the
core's cycle sums: for every step the step speed and acceleration, the road-load force, the tractive
power, the regen and battery power, then the weighted sum. It reads only raw data (the cycle's time
and speed samples and counted-step mask, the vehicle's test mass and SI road load, the parameters),
never the core's physics, so a ratio "core vs per-step numpy" compares two independent codes that
must agree (bench.py checks they do, untimed, before timing).

``python_loop_battery_j`` is the same model as a Python ``for`` loop over the steps, for context.
"""

from __future__ import annotations

import math

import numpy as np

#: Thesis Eq. (3.6): rotating-inertia factor on the test mass.
INERTIA_FACTOR = 1.04
J_PER_WH = 3600.0
M_PER_MI = 1609.344


def cycle_arrays(cycle) -> dict[str, np.ndarray]:
    """The raw samples of a cycle: time [s], speed [m/s], counted-step mask."""
    return {
        "time_s": np.asarray(cycle.time_s, dtype=float),
        "speed_mps": np.asarray(cycle.speed_mps, dtype=float),
        "step_mask": np.asarray(cycle.step_mask, dtype=bool),
    }


def vehicle_row(vehicle) -> dict[str, float]:
    a_n, b, c = vehicle.road_load_si
    return {"mass_kg": float(vehicle.test_mass_kg), "a_n": float(a_n), "b": float(b), "c": float(c)}


def params_row(p) -> dict[str, float]:
    return {
        "me": float(p.marginal_efficiency),
        "off": float(p.offset_w),
        "acc": float(p.accessory_w),
        "rf": float(p.regen_fraction),
        "cutoff": float(p.cutoff_mps),
        "pmax": float(p.max_regen_w),
    }


def per_step(time_s, speed_mps, step_mask, *, mass_kg, a_n, b, c, me, off, acc, rf, cutoff, pmax):
    """Battery energy [J], tractive energy [J], distance [m] and counted time [s], step by step.

    Vehicle and parameter values may be arrays (a batch along axis 0, shape (K,) or (K, 1)); the steps
    are the last axis.
    """

    def col(x):
        x = np.asarray(x, dtype=float)
        return x[..., None] if x.ndim else x

    dt = np.diff(time_s)
    v = 0.5 * (speed_mps[1:] + speed_mps[:-1])  # Eq. (3.4)
    accel = np.diff(speed_mps) / dt  # Eq. (3.5)
    force = col(a_n) + col(b) * v + col(c) * v * v + col(mass_kg) * INERTIA_FACTOR * accel  # Eq. (3.2)-(3.6)
    p_tr = force * v  # Eq. (3.7)
    moving = v > 0.0
    brake = moving & (p_tr < 0.0)
    regen_on = brake & (v > col(cutoff))
    p_regen = np.where(regen_on, np.maximum(col(rf) * p_tr, -col(pmax)), 0.0)  # Eq. (3.14)-(3.15)
    p_motor = np.where(brake, p_regen * col(me), p_tr / col(me)) + col(off)  # Eq. (3.12)-(3.16)
    p_bat = np.where(moving, p_motor, 0.0) + col(acc)  # Eq. (3.17)
    w = np.where(step_mask, dt, 0.0)
    return p_bat @ w, p_tr @ w, float(v @ w), float(w.sum())


def battery_wh_per_mi(cycle: dict, vehicle: dict, params: dict):
    e_bat, _, dist_m, _ = per_step(**cycle, **vehicle, **params)
    return e_bat / J_PER_WH / (dist_m / M_PER_MI)


def net_line(cycles: list[dict], vehicle: dict, params: dict) -> tuple[float, float]:
    """Model net Willans line through the cycle-average (tractive, battery) powers [kW]: (ME_net, offset_net)."""
    x, y = [], []
    for cycle in cycles:
        e_bat, e_tr, _, t = per_step(**cycle, **vehicle, **params)
        x.append(e_tr / t / 1000.0)
        y.append(e_bat / t / 1000.0)
    slope, offset = np.polyfit(x, y, 1)
    return 1.0 / slope, offset


def fleet(cycles: list[dict], vehicles: dict[str, np.ndarray], params: dict[str, np.ndarray]) -> list:
    """Battery energy of K vehicles (arrays of shape (K,)) on each cycle, step by step: (K, N) arrays."""
    return [per_step(**cycle, **vehicles, **params)[0] for cycle in cycles]


def grid(cycle: dict, vehicle: dict, params: dict, name: str, values: np.ndarray):
    """Battery energy [J] with one parameter taking each of ``values`` (a (K, N) evaluation)."""
    return per_step(**cycle, **vehicle, **{**params, name: np.asarray(values, dtype=float)})[0]


def exact_fit_family(cycles: list[dict], vehicle: dict, params: dict, targets_kw, me, rf):
    """(offset, accessory) [W] hitting two cycle-average battery powers exactly over a (ME, RF) grid.

    Per step with offset = accessory = 0 at every grid point, then the 2x2 solve: the battery power is
    that plus offset × moving share plus accessory.
    """
    me_g, rf_g = np.meshgrid(np.asarray(me, float), np.asarray(rf, float), indexing="ij")
    base = {**params, "me": me_g.ravel(), "rf": rf_g.ravel(), "off": 0.0, "acc": 0.0}
    rows = []
    for cycle, target in zip(cycles, targets_kw, strict=True):
        e_bat, _, _, t = per_step(**cycle, **vehicle, **base)
        v = 0.5 * (cycle["speed_mps"][1:] + cycle["speed_mps"][:-1])
        w = np.where(cycle["step_mask"], np.diff(cycle["time_s"]), 0.0)
        beta = float(w[v > 0].sum()) / t
        rows.append((target * 1000.0 - e_bat / t, beta))
    (r1, b1), (r2, b2) = rows
    det = b1 - b2
    offset = (r1 - r2) / det
    accessory = r1 - b1 * offset
    return offset.reshape(me_g.shape), accessory.reshape(me_g.shape)


def python_loop_battery_j(cycle: dict, vehicle: dict, params: dict) -> float:
    """The same per-step model as a plain Python loop over the steps (no numpy in the loop)."""
    t, s, mask = cycle["time_s"].tolist(), cycle["speed_mps"].tolist(), cycle["step_mask"].tolist()
    m, a_n, b, c = vehicle["mass_kg"], vehicle["a_n"], vehicle["b"], vehicle["c"]
    me, off, acc, rf, cutoff, pmax = (params[k] for k in ("me", "off", "acc", "rf", "cutoff", "pmax"))
    total = 0.0
    for i in range(len(t) - 1):
        if not mask[i]:
            continue
        dt = t[i + 1] - t[i]
        v = 0.5 * (s[i] + s[i + 1])
        p_tr = (a_n + b * v + c * v * v + m * INERTIA_FACTOR * (s[i + 1] - s[i]) / dt) * v
        if v <= 0.0:
            p = acc
        elif p_tr < 0.0:
            p_regen = max(rf * p_tr, -pmax) if v > cutoff else 0.0
            p = p_regen * me + off + acc
        else:
            p = p_tr / me + off + acc
        total += p * dt
    return total


def check_close(name: str, got, want, rel: float = 1e-9) -> None:
    """Raise if the baseline and the core disagree: a ratio between two different answers means nothing."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    if not np.allclose(got, want, rtol=rel, atol=0.0, equal_nan=True):
        worst = float(np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-300)))
        raise AssertionError(f"{name}: per-step baseline and core differ (worst relative {worst:.2e} > {rel:g})")
    if not math.isfinite(float(np.sum(got))):
        raise AssertionError(f"{name}: baseline gave a non-finite value")
