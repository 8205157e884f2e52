"""EPA test data as cycle-average powers, Eq. (3.21)-(3.25).

EPA's City (UDDS) and Highway (HWFET) fuel economy give DC battery energy per
mile, and with the cycle's distance and time a cycle-average battery power.
The whole US06 is combined from its measured City and Highway parts by
distance, where a vehicle has them.
"""

from __future__ import annotations

from .cycles import Cycle, load_cycle
from .errors import MissingDataError
from .vehicles import Vehicle

#: Cycles whose EPA value is combined from parts, by distance.
COMBINED_FROM_PARTS = {"us06": ("us06-city", "us06-highway")}


def battery_kw_cycle_avg(dc_wh_per_mi: float, cycle: Cycle) -> float:
    """Cycle-average battery power ``E_DC·d_cyc·3.6 / t_cyc`` [kW], Eq. (3.24)."""
    return dc_wh_per_mi * cycle.distance_mi * 3.6 / cycle.duration_s


def epa_dc_wh_per_mi(vehicle: Vehicle, cycle_id: str) -> float | None:
    """Measured DC energy per mile [Wh/mi] on a cycle, or None where there is none.

    ``us06`` is combined from ``us06-city`` and ``us06-highway`` by distance.
    """
    direct = vehicle.dc_wh_per_mi(cycle_id)
    if direct is not None:
        return direct
    parts = COMBINED_FROM_PARTS.get(cycle_id)
    if parts is None:
        return None
    values = [value for part in parts if (value := vehicle.dc_wh_per_mi(part)) is not None]
    if len(values) < len(parts):
        return None
    distances = [load_cycle(part).distance_mi for part in parts]
    return sum(v * d for v, d in zip(values, distances, strict=True)) / sum(distances)


def cycles_with_epa_data(vehicle: Vehicle) -> list[str]:
    """Built-in cycle ids on which the vehicle has measured (or combined) EPA data."""
    from .cycles import cycle_ids

    return [cid for cid in cycle_ids() if epa_dc_wh_per_mi(vehicle, cid) is not None]


def require_epa_dc_wh_per_mi(vehicle: Vehicle, cycle_id: str) -> float:
    """Like :func:`epa_dc_wh_per_mi` but raise when there is no measured value."""
    value = epa_dc_wh_per_mi(vehicle, cycle_id)
    if value is None:
        have = ", ".join(cycles_with_epa_data(vehicle))
        raise MissingDataError(
            f"{vehicle.name} has no measured EPA energy on cycle {cycle_id!r}; cycles with measured data: {have}"
        )
    return value
