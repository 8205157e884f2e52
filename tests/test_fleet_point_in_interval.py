"""The fleet's fits lie inside the intervals ``fleet --uncertainty`` reports with them, by the single-vehicle rule.

``fit --uncertainty``, Tune, Validate and the report give the shortest 90 % interval that holds the fit
(docs/METHOD.md "The fit and its interval"); ``fleet --uncertainty`` still gave equal-tailed ones, and the fleet
fit (the thesis's rule, often at a plausible bound) fell outside: of the 60 fitted ME, offset, accessory and RF
values of the 15 Teslas ``--year 2019`` selects, 25 lay outside on c061ce6 (2,000 draws); over the whole catalogue
844 of the 2,328 fitted values (6,000 draws). The fleet now goes through the same helper (``willans_core.uncertainty.intervals_containing``): checked
here through the CLI's JSON for the 2019 Teslas (small: 2,000 draws), and, vehicle by vehicle, against the
single-vehicle path for the same seed and draws.
"""

from __future__ import annotations

import json

import pytest
from support import run_cli

from willans_core import autofit
from willans_core.fleet import fleet_results
from willans_core.params import TUNED_PARAMETERS
from willans_core.uncertainty import QUANTITIES, fit_uncertainty, fleet_uncertainty

#: Few draws keep the test lean; the rule holds for any number of draws.
SAMPLES = 2_000
SEED = 3
#: 2019 Model 3 Mid Range (ME 90.4 %, a fit outside the plausible ranges), Model S Performance 19" (ME 98.8 %,
#: RF 74 %: outside), Model X Standard Range (ME 98 % at its bound, RF 78.5 %).
SINGLE = ("epa-2019-tsl-3r118-101926-0", "epa-2019-tsl-sd219-295248-1", "epa-2019-tsl-xd019-133320-0")


def test_every_fleet_fit_lies_inside_its_interval_in_the_cli_json(capsys):
    code, out, err = run_cli(
        capsys, "fleet", "--make", "tesla", "--year", "2019", "--uncertainty", "--samples", str(SAMPLES), "--json"
    )
    assert code == 0, err
    rows = json.loads(out)
    rows = rows["rows"] if isinstance(rows, dict) else rows
    identified = [r for r in rows if r["identified"]]
    assert len(identified) >= 8, [r["vehicle_id"] for r in rows]
    outside = [
        (row["vehicle_id"], name, row[f"fit_{name}"], row[f"{name}_low"], row[f"{name}_high"])
        for row in identified
        for name in TUNED_PARAMETERS
        if not row[f"{name}_low"] <= row[f"fit_{name}"] <= row[f"{name}_high"]
    ]
    assert not outside, f"{len(outside)} fitted values outside their intervals: {outside}"
    for row in identified:
        assert row["interval_kind"] == "shortest containing the fit"
        shown = {name: row[f"fit_{name}"] for name in TUNED_PARAMETERS}
        shown |= {"marginal_efficiency_net": row["marginal_efficiency_net"], "offset_net_kw": row["offset_net_kw"]}
        for name in QUANTITIES:
            low, high = row[f"{name}_low"], row[f"{name}_high"]
            for value in (shown[name], row[f"{name}_point"]):
                assert low <= value <= high, (row["vehicle_id"], name, value, low, high)
        for name in TUNED_PARAMETERS:
            assert row[f"{name}_point"] == row[f"fit_{name}"]


@pytest.mark.parametrize("vehicle_id", SINGLE)
def test_the_fleet_interval_is_the_single_vehicle_one(vehicle_id):
    """One vehicle through the fleet path and through ``fit_uncertainty(point=autofit)``: same seed and draws, same
    intervals (the fleet draws all its vehicles from one stream, so a vehicle's draws depend on its fleet; a fleet of
    one draws what the single path draws)."""
    fits = fleet_results([v for v in fleet_results(make="tesla", year=2019).vehicles if v.vehicle_id == vehicle_id])
    [vehicle] = fits.vehicles
    fleet = fleet_uncertainty([vehicle], fits=fits, samples=SAMPLES, seed=SEED)
    single = fit_uncertainty(vehicle, point=autofit(vehicle, with_family=False).params, samples=SAMPLES, seed=SEED)
    assert fleet.identified[0] and single.identified
    for j, name in enumerate(QUANTITIES):
        low, high = single.intervals[name]
        assert fleet.low[0, j] == pytest.approx(low, rel=1e-9, abs=1e-9), name  # rounding of the two net lines
        assert fleet.high[0, j] == pytest.approx(high, rel=1e-9, abs=1e-9), name
        assert fleet.point[0, j] == pytest.approx(single.point[name], rel=1e-9, abs=1e-9), name
