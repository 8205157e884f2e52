"""Powertrain efficiency from the Willans line, Eq. (4.1).

``P_in = P_out·slope + offset``. Propel: slope 1/ME, so the efficiency
``η = P_out / (P_out/ME + offset)`` climbs with load toward ME and never
exceeds it. Regen: for a regen power ``P_in`` at the wheel, the battery gets
``P_in·ME - offset``, an efficiency ``(P_in·ME - offset)/P_in``, negative
below ``offset/ME``. docs/METHOD.md §6's generic example: slope 2.5 and offset 1 kW
give a marginal efficiency of 40 %.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .cycles import load_cycle
from .powertrain import PowertrainParams
from .simulation import simulate
from .vehicles import Vehicle


def willans_input_w(p_out_w, slope, offset_w):
    """Input power of a Willans line ``P_in = P_out·slope + offset`` [W], Eq. (4.1)."""
    return np.asarray(p_out_w, dtype=float) * slope + offset_w


def willans_efficiency(p_out_w, slope, offset_w):
    """Efficiency ``P_out / P_in`` of a generic Willans line (0 at zero output)."""
    p_out = np.asarray(p_out_w, dtype=float)
    p_in = willans_input_w(p_out, slope, offset_w)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(p_in > 0, p_out / np.where(p_in > 0, p_in, 1.0), 0.0)


def propel_efficiency(p_out_w, marginal_efficiency, offset_w):
    """Propel efficiency ``P_out / (P_out/ME + offset)`` for wheel output power [W]."""
    return willans_efficiency(p_out_w, 1.0 / np.asarray(marginal_efficiency, dtype=float), offset_w)


def regen_efficiency(p_in_w, marginal_efficiency, offset_w):
    """Regen efficiency ``(P_in·ME - offset) / P_in`` for regen power at the wheel [W] (> 0)."""
    p_in = np.asarray(p_in_w, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(p_in > 0, (p_in * marginal_efficiency - offset_w) / np.where(p_in > 0, p_in, 1.0), np.nan)


def efficiency_curves(
    vehicle: Vehicle,
    params: PowertrainParams | None = None,
    cycles: Sequence[str] = ("udds", "hwfet"),
    *,
    points: int = 200,
) -> dict[str, np.ndarray]:
    """Propel and regen efficiency over the power range the cycles use.

    Returns
    -------
    dict
        ``propel_power_w`` (0 to the largest propel tractive power),
        ``propel_efficiency``, ``regen_power_w`` (0 to the largest regen power
        at the wheel, as a positive number) and ``regen_efficiency``.
    """
    params = vehicle.preset if params is None else params
    max_propel = 0.0
    max_regen = 0.0
    for cycle_id in cycles:
        traces = simulate(vehicle, load_cycle(cycle_id), params).traces
        max_propel = max(max_propel, float(traces["p_tractive_w"].max()))
        max_regen = max(max_regen, float(-traces["p_regen_w"].min()))
    propel_p = np.linspace(0.0, max(max_propel, 1.0), points)
    regen_p = np.linspace(0.0, max(max_regen, 1.0), points)[1:]
    return {
        "propel_power_w": propel_p,
        "propel_efficiency": propel_efficiency(propel_p, params.marginal_efficiency, params.offset_w),
        "regen_power_w": regen_p,
        "regen_efficiency": regen_efficiency(regen_p, params.marginal_efficiency, params.offset_w),
    }
