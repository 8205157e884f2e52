"""The Tune page's closed form: the few cycle sums the four tuned parameters act on.

For one vehicle, cycle, cutoff and regen power limit the phase of every step is
fixed, so each per-phase energy of a run is a closed-form function of ME,
offset, accessory load and RF (see :class:`~willans_core.simulation.CycleSums`):

    E_bat+  = E_TR+/ME + (offset + P_accy)·t_propel
    E_bat-  = ME·E_regen + (offset + P_accy)·t_brake
    E_idle  = P_accy·t_idle
    E_regen = RF·(S - S_k) - P_max·W_k,  k = #{regen-active braking steps with P_TR ≤ -P_max/RF}

where ``S`` is ``Σ P_TR·Δt`` over the regen-active braking steps and ``S_k, W_k``
are the sums of ``P_TR·Δt`` and ``Δt`` over the ``k`` most negative of them
(Eq. 3.14 with the limit applied step by step, regrouped). As RF ≤ 1, only
steps with ``P_TR < -P_max`` can ever be clipped: those alone are shipped,
sorted, with their prefix sums, so the limit is applied exactly by a binary
search. :func:`tune_sums` returns these sums as plain JSON-able numbers for
the browser, and :func:`evaluate` is the same arithmetic in Python (the
reference the browser's evaluation is tested against, next to
:func:`~willans_core.simulation.simulate`).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .cycles import Cycle
from .efficiency import propel_efficiency, regen_efficiency
from .epa import battery_kw_cycle_avg, epa_dc_wh_per_mi
from .powertrain import PowertrainParams
from .simulation import simulate, vehicle_cycle_sums
from .units import J_PER_WH, M_PER_MI
from .vehicles import Vehicle

#: Points of the efficiency curves and of each Willans line (as efficiency_curves and willans_lines_kw draw them).
EFFICIENCY_POINTS = 200
LINE_POINTS = 60


def cycle_tune_sums(vehicle: Vehicle, cycle: Cycle, *, cutoff_mps: float, max_regen_w: float) -> dict:
    """The sums of one cycle (see the module doc), as plain floats and lists."""
    base = PowertrainParams(
        marginal_efficiency=1.0,
        offset_w=0.0,
        accessory_w=0.0,
        regen_fraction=1.0,
        cutoff_mps=cutoff_mps,
        max_regen_w=math.inf,
    )
    run = simulate(vehicle, cycle, base)
    e = run.energies
    sums = vehicle_cycle_sums(vehicle, cycle, cutoff_mps=cutoff_mps)
    powers = sums.regen_power_w
    weights = sums.regen_weight_s
    active = weights > 0
    m = int(np.searchsorted(powers, -max_regen_w, side="right")) if math.isfinite(max_regen_w) else 0
    p_tr = run.traces["p_tractive_w"]
    epa = epa_dc_wh_per_mi(vehicle, cycle.cycle_id) if cycle.built_in else None
    return {
        "id": cycle.cycle_id,
        "name": cycle.name,
        "duration_s": float(e.duration_s),
        "distance_m": float(e.distance_m),
        "idle_s": float(e.idle_s),
        "propel_s": float(e.propel_s),
        "brake_s": float(e.brake_s),
        "tractive_propel_j": float(e.tractive_propel_j),
        "tractive_brake_j": float(e.tractive_brake_j),
        "regen_active_j": float(sums.regen_active_brake_j),
        "regen_active_min_w": float(powers[active].min()) if active.any() else 0.0,
        "clip_power_w": [float(x) for x in powers[:m]],
        "clip_cum_pw": [float(x) for x in sums.regen_cum_pw[: m + 1]],
        "clip_cum_w": [float(x) for x in sums.regen_cum_w[: m + 1]],
        "p_min_w": float(p_tr.min()),
        "p_max_w": float(p_tr.max()),
        "epa_wh_per_mi": epa,
        "epa_battery_kw": None if epa is None else float(battery_kw_cycle_avg(epa, cycle)),
    }


def tune_sums(
    vehicle: Vehicle,
    cycles: Sequence[Cycle],
    *,
    cutoff_mps: float,
    max_regen_w: float,
    efficiency_cycles: Sequence[str] = ("udds", "hwfet"),
) -> dict:
    """Everything the Tune page's charts need, for one vehicle, cycle set, cutoff and regen limit.

    ``cycles`` are the cycles to evaluate (City and Highway first, then the selected one if it
    differs); ``max_regen_w`` may be ``inf`` (no limit). The result is JSON-able: ``None`` for
    "no limit" and for a cycle without an EPA value.
    """
    per_cycle = [cycle_tune_sums(vehicle, c, cutoff_mps=cutoff_mps, max_regen_w=max_regen_w) for c in cycles]
    eff = [c for c in per_cycle if c["id"] in efficiency_cycles] or per_cycle
    return {
        "vehicle": vehicle.vehicle_id,
        "vehicle_name": vehicle.name,
        "cutoff_mps": float(cutoff_mps),
        "max_regen_w": None if math.isinf(max_regen_w) else float(max_regen_w),
        "j_per_wh": J_PER_WH,
        "m_per_mi": M_PER_MI,
        "efficiency_points": EFFICIENCY_POINTS,
        "line_points": LINE_POINTS,
        # efficiency_curves: 0 to the largest propel tractive power (RF- and ME-free) of the City/Highway cycles
        "efficiency_propel_max_w": max(c["p_max_w"] for c in eff),
        "efficiency_regen_active_min_w": min(c["regen_active_min_w"] for c in eff),
        "cycles": per_cycle,
    }


# ---- the same arithmetic in Python: the reference of the browser's evaluation ----------------------------------------


def regen_j(cycle_sums: dict, regen_fraction: float, max_regen_w: float | None) -> float:
    """``E_regen`` [J] of one cycle (≤ 0): RF·(S − S_k) − P_max·W_k."""
    rf = float(regen_fraction)
    total = cycle_sums["regen_active_j"]
    if max_regen_w is None or rf <= 0.0:
        return rf * total
    k = bisect.bisect_right(cycle_sums["clip_power_w"], -max_regen_w / rf)
    return rf * (total - cycle_sums["clip_cum_pw"][k]) - max_regen_w * cycle_sums["clip_cum_w"][k]


def evaluate_cycle(cycle_sums: dict, params: dict, max_regen_w: float | None) -> dict:
    """Per-phase energies [J] and per-mile values [Wh/mi] of one cycle for tuned parameters (SI names)."""
    c = cycle_sums
    me, off, acc, rf = (params[k] for k in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"))
    e_regen = regen_j(c, rf, max_regen_w)
    e = {
        "tractive_propel_j": c["tractive_propel_j"],
        "tractive_brake_j": c["tractive_brake_j"],
        "tractive_regen_j": e_regen,
        "battery_propel_j": c["tractive_propel_j"] / me + (off + acc) * c["propel_s"],
        "battery_brake_j": e_regen * me + (off + acc) * c["brake_s"],
        "battery_idle_j": acc * c["idle_s"],
    }
    e["tractive_net_j"] = e["tractive_propel_j"] + e["tractive_brake_j"]
    e["battery_net_j"] = e["battery_propel_j"] + e["battery_brake_j"] + e["battery_idle_j"]
    miles = c["distance_m"] / M_PER_MI
    e["battery_net_wh_per_mi"] = e["battery_net_j"] / J_PER_WH / miles if miles > 0 else math.nan
    e["tractive_kw"] = e["tractive_net_j"] / c["duration_s"] / 1000.0
    e["battery_kw"] = e["battery_net_j"] / c["duration_s"] / 1000.0
    return e


def evaluate(sums: dict, params: dict) -> dict:
    """Every number the Tune page shows, from :func:`tune_sums` and the four tuned parameters.

    Returns per-cycle energies, the model and EPA net lines through City and Highway
    (``slope``, ``offset_net_kw``), the residuals [% of EPA] and the efficiency curves.
    """
    pmax = sums["max_regen_w"]
    cycles = {c["id"]: evaluate_cycle(c, params, pmax) for c in sums["cycles"]}
    by_id = {c["id"]: c for c in sums["cycles"]}
    out: dict[str, Any] = {"cycles": cycles}
    city, highway = (by_id.get("udds"), by_id.get("hwfet"))
    if city is not None and highway is not None:
        x1, x2 = cycles["udds"]["tractive_kw"], cycles["hwfet"]["tractive_kw"]
        slope = (cycles["hwfet"]["battery_kw"] - cycles["udds"]["battery_kw"]) / (x2 - x1)
        out["model_line"] = {"slope": slope, "offset_net_kw": cycles["udds"]["battery_kw"] - slope * x1}
        if city["epa_battery_kw"] is not None and highway["epa_battery_kw"] is not None:
            epa_slope = (highway["epa_battery_kw"] - city["epa_battery_kw"]) / (x2 - x1)
            out["epa_line"] = {"slope": epa_slope, "offset_net_kw": city["epa_battery_kw"] - epa_slope * x1}
        out["residual_pct"] = {
            cid: (cycles[cid]["battery_net_wh_per_mi"] - by_id[cid]["epa_wh_per_mi"])
            / by_id[cid]["epa_wh_per_mi"]
            * 100
            for cid in ("udds", "hwfet")
            if by_id[cid]["epa_wh_per_mi"]
        }
    n = sums["efficiency_points"]
    rf, me, off = params["regen_fraction"], params["marginal_efficiency"], params["offset_w"]
    max_regen = min(rf * -sums["efficiency_regen_active_min_w"], math.inf if pmax is None else pmax)
    propel_p = np.linspace(0.0, max(sums["efficiency_propel_max_w"], 1.0), n)
    regen_p = np.linspace(0.0, max(max_regen, 1.0), n)[1:]
    out["efficiency"] = {
        "propel_power_w": propel_p,
        "propel_efficiency": propel_efficiency(propel_p, me, off),
        "regen_power_w": regen_p,
        "regen_efficiency": regen_efficiency(regen_p, me, off),
    }
    return out


__all__ = ["cycle_tune_sums", "evaluate", "evaluate_cycle", "regen_j", "tune_sums"]
