"""Where the energy goes: flows for an energy-flow diagram, cumulative energy.

Flows follow the bi-directional Willans line, per mile of the counted steps:
the battery feeds the motor (propel), the accessories and the offset while
braking; the motor delivers ``E_TR+`` to the wheels and loses
``E_TR+·(1/ME - 1) + offset·t_propel``; the wheels lose the net tractive
energy to road load and hand ``|E_TR-|`` to braking, of which ``|E_regen|``
goes to the motor (``|E_regen|·ME`` back to the battery) and the rest to the
friction brakes. Discharge minus recharge equals the net battery energy.
"""

from __future__ import annotations

import numpy as np

from .simulation import SimulationResult
from .units import J_PER_WH

BATTERY_OUT = "Battery (discharge)"
BATTERY_IN = "Battery (recharge)"
MOTOR = "Motor & inverter (propel)"
WHEELS = "Wheels"
ROAD = "Road load (drag, rolling, grade)"
BRAKING = "Braking"
FRICTION = "Friction brakes"
REGEN = "Regen"
ACCESSORIES = "Accessories"
LOSSES = "Powertrain losses"


def energy_flows(result: SimulationResult) -> tuple[list[tuple[str, str, float]], str]:
    """(source, target, value) flows, all positive, for one run, and their unit.

    The unit is Wh/mi, or Wh for a cycle that covers no distance (per mile
    is undefined there).
    """
    e = result.energies
    moved = e.distance_m > 0.0
    per_mi = 1.0 / (J_PER_WH * e.distance_mi) if moved else 1.0 / J_PER_WH
    propel = float(e.tractive_propel_j)
    brake = -float(e.tractive_brake_j)
    regen = -float(e.tractive_regen_j)
    propel_loss, regen_loss = float(e.propel_loss_j), float(e.regen_loss_j)
    flows = [
        (BATTERY_OUT, MOTOR, propel + propel_loss),
        (BATTERY_OUT, ACCESSORIES, float(e.accessory_j)),
        (BATTERY_OUT, LOSSES, float(e.brake_offset_j)),
        (MOTOR, WHEELS, propel),
        (MOTOR, LOSSES, propel_loss),
        (WHEELS, ROAD, propel - brake),
        (WHEELS, BRAKING, brake),
        (BRAKING, FRICTION, brake - regen),
        (BRAKING, REGEN, regen),
        (REGEN, BATTERY_IN, regen - regen_loss),
        (REGEN, LOSSES, regen_loss),
    ]
    return [(s, t, v * per_mi) for s, t, v in flows if v * per_mi > 1e-9], "Wh/mi" if moved else "Wh"


def cumulative_wh(result: SimulationResult) -> dict[str, np.ndarray]:
    """Cumulative net battery, net tractive and regen energy over the counted steps [Wh]."""
    traces = result.traces
    weight = result.cycle.step_weight_s / J_PER_WH
    return {
        "cum_battery_wh": np.cumsum(traces["p_battery_w"] * weight),
        "cum_tractive_wh": np.cumsum(traces["p_tractive_w"] * weight),
        "cum_regen_wh": np.cumsum(traces["p_regen_w"] * weight),
    }
