"""The Tune page's closed form (willans_core.closed_form) against the step-by-step model.

``evaluate`` on ``tune_sums`` must give what ``simulate`` gives, for random parameter sets and regen
limits that bind, to a relative 1e-9 (invariant: the closed form is the same sum regrouped, see
the module doc). The browser's copy of this arithmetic is checked the same way in
tests/test_tune_browser.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from willans_core import PowertrainParams, load_cycle, load_vehicle, model_net_line, simulate
from willans_core.closed_form import evaluate, regen_j, tune_sums
from willans_core.efficiency import efficiency_curves

CYCLES = ("udds", "hwfet", "us06", "us06-city")


@pytest.mark.parametrize(
    ("vehicle_id", "limit_w"),
    [("bmw-i3-2017", math.inf), ("bmw-i3-2017", 15_000.0), ("tesla-model-x-lr-2019", 30_000.0)],
)
def test_evaluate_equals_simulate(vehicle_id, limit_w):
    vehicle = load_vehicle(vehicle_id)
    cycles = [load_cycle(c) for c in CYCLES]
    cutoff = vehicle.preset.cutoff_mps
    sums = tune_sums(vehicle, cycles, cutoff_mps=cutoff, max_regen_w=limit_w)
    json.dumps(sums, allow_nan=False)  # plain JSON for the browser
    rng = np.random.default_rng(7)
    binding = 0
    for _ in range(40):
        p = {
            "marginal_efficiency": rng.uniform(0.6, 1.0),
            "offset_w": rng.uniform(0, 2000),
            "accessory_w": rng.uniform(0, 3000),
            "regen_fraction": rng.uniform(0.5, 1.0),
        }
        params = PowertrainParams(**p, cutoff_mps=cutoff, max_regen_w=limit_w)
        out = evaluate(sums, p)
        for cycle, c_sums in zip(cycles, sums["cycles"], strict=True):
            e = simulate(vehicle, cycle, params).energies
            got = out["cycles"][cycle.cycle_id]
            for field in ("tractive_regen_j", "battery_propel_j", "battery_brake_j", "battery_idle_j", "battery_net_j"):
                assert got[field] == pytest.approx(float(getattr(e, field)), rel=1e-9, abs=1e-9), field
            binding += int(p["regen_fraction"] * c_sums["regen_active_min_w"] < -limit_w)
        line = model_net_line(vehicle, params)
        assert out["model_line"]["slope"] == pytest.approx(line.slope, rel=1e-9)
        assert out["model_line"]["offset_net_kw"] == pytest.approx(line.offset_net_kw, rel=1e-9)
        curves = efficiency_curves(vehicle, params)
        for key, values in curves.items():
            assert np.allclose(out["efficiency"][key], values, rtol=1e-9, atol=1e-12), key
    if math.isfinite(limit_w):
        assert binding > 20, "the limit binds in many runs"


def test_only_steps_that_can_be_clipped_are_shipped():
    """With RF ≤ 1 only braking steps below -P_max can hit the limit; the rest need no list."""
    vehicle = load_vehicle("bmw-i3-2017")
    udds = load_cycle("udds")
    none = tune_sums(vehicle, [udds], cutoff_mps=vehicle.preset.cutoff_mps, max_regen_w=math.inf)["cycles"][0]
    some = tune_sums(vehicle, [udds], cutoff_mps=vehicle.preset.cutoff_mps, max_regen_w=15_000.0)["cycles"][0]
    assert none["clip_power_w"] == [] and none["clip_cum_pw"] == [0.0]
    assert some["clip_power_w"] and all(p <= -15_000.0 for p in some["clip_power_w"])
    assert some["clip_power_w"] == sorted(some["clip_power_w"])
    # Hand-worked: RF = 0 gives no regen; at RF = 1 each shipped step gives exactly -P_max.
    assert regen_j(some, 0.0, 15_000.0) == 0.0
    unclipped = some["regen_active_j"] - some["clip_cum_pw"][-1]
    assert regen_j(some, 1.0, 15_000.0) == pytest.approx(unclipped - 15_000.0 * some["clip_cum_w"][-1], rel=1e-12)
