"""Prediction beyond City and Highway (docs/METHOD.md §8).

Parameters tuned on City and Highway predict any other cycle; where EPA or
thesis measurements exist (the Tesla Model X on US06 City and Highway) the
prediction is compared with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .cycles import Cycle
from .epa import epa_dc_wh_per_mi
from .errors import ParameterError
from .powertrain import PowertrainParams
from .simulation import simulate
from .vehicles import Vehicle


@dataclass(frozen=True, kw_only=True)
class Prediction:
    """Predicted and measured DC energy per mile on one cycle [Wh/mi]."""

    vehicle: str
    cycle: str
    battery_wh_per_mi: float
    measured_wh_per_mi: float | None
    pct_diff: float | None

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "vehicle": self.vehicle,
            "cycle": self.cycle,
            "battery_wh_per_mi": self.battery_wh_per_mi,
            "measured_wh_per_mi": self.measured_wh_per_mi,
            "pct_diff": self.pct_diff,
        }


def predict(
    vehicle: Vehicle, cycle: Cycle, params: PowertrainParams | None = None, *, grade_pct: float = 0.0
) -> Prediction:
    """Predict the net battery energy per mile on a cycle; compare with measured data.

    ``pct_diff`` is (predicted - measured) / measured × 100, or None where the
    vehicle has no measurement on that cycle (user cycles never have one).
    """
    energies = simulate(vehicle, cycle, params, grade_pct=grade_pct).energies
    predicted = float(energies.battery_net_wh_per_mi)  # NaN for a cycle with no distance
    measured = epa_dc_wh_per_mi(vehicle, cycle.cycle_id) if cycle.built_in and grade_pct == 0.0 else None
    if not math.isfinite(predicted):
        raise ParameterError(f"cycle {cycle.name!r} covers no distance, so energy per mile is undefined")
    pct = None if measured is None else (predicted - measured) / measured * 100.0
    return Prediction(
        vehicle=vehicle.vehicle_id,
        cycle=cycle.cycle_id,
        battery_wh_per_mi=predicted,
        measured_wh_per_mi=measured,
        pct_diff=pct,
    )
