"""Calibration of the uncertainty method: 90 % intervals cover the truth 90 ± 3 % of the time.

What "the truth" is: two EPA points cannot identify four parameters, so a single vehicle's true
parameters are not recoverable and frequentist coverage at a fixed truth is not defined by the
data alone. The method is Bayesian (docs/METHOD.md "Uncertainty"): a prior (uniform over the
plausible ranges) and a likelihood (the measured test-to-test spread). Its intervals are
calibrated in the Bayesian sense: when the true parameters are drawn from that same prior and the
EPA values from that same likelihood, a 90 % interval holds the truth in 90 % of trials. This test
does exactly that.

Trials: TRIALS = 1,200 synthetic vehicles, seed SEED = 20261216. Each takes the road load, mass,
cutoff and regen limit of one of the eight thesis vehicles (in turn), true ME, offset, accessory
and RF drawn uniformly from the plausible ranges (docs/METHOD.md §5), true City and Highway energies
from the model (``CycleSums.battery_j``), and EPA values with log errors drawn from the measured
spread (City 2.31 %, Highway 1.47 %, correlation 0.58; assets/vehicles/epa_repeat_spread.csv).
Every second trial is catalogue-like: its true charging efficiency is drawn from 85-92 % while the
method assumes 0.88 and integrates over that band. The truth of ME_net and offset_net is the net
line through the true (noise-free) points. Each of the six 90 % intervals must hold the truth in
87-93 % of the trials (90 ± 3 %; the binomial standard error at 1,200 trials is 0.87 %).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from willans_core.cycles import load_cycle
from willans_core.netline import CITY_HIGHWAY
from willans_core.powertrain import PLAUSIBLE_RANGES
from willans_core.simulation import vehicle_cycle_sums
from willans_core.uncertainty import QUANTITIES, fleet_uncertainty, measured_spread
from willans_core.units import J_PER_WH, WH_PER_GALLON_EQUIVALENT
from willans_core.vehicles import PLAUSIBLE_CHARGE_EFFICIENCY, all_vehicles

SEED = 20261216
TRIALS = 1200
SAMPLES = 3000
LEVEL = 0.9
TOLERANCE = 0.03


@pytest.fixture(scope="module")
def trials():
    rng = np.random.default_rng(SEED)
    spread = measured_spread()
    base = all_vehicles()
    cycles = [load_cycle(c) for c in CITY_HIGHWAY]
    truth = {n: rng.uniform(*PLAUSIBLE_RANGES[n], TRIALS) for n in QUANTITIES[:4]}
    assumed = np.arange(TRIALS) % 2 == 1
    eta_assumed = 0.88
    eta_true = np.where(assumed, rng.uniform(*PLAUSIBLE_CHARGE_EFFICIENCY, TRIALS), np.nan)
    eps = rng.multivariate_normal([0.0, 0.0], spread.covariance(), size=TRIALS)
    energy_j = np.empty((TRIALS, 2))
    tractive_kw = np.empty((TRIALS, 2))
    which = np.arange(TRIALS) % len(base)
    for j, v in enumerate(base):
        rows = which == j
        eta_true[rows & ~assumed] = v.charge_efficiency
        for k, cycle in enumerate(cycles):
            sums = vehicle_cycle_sums(v, cycle, cutoff_mps=v.preset.cutoff_mps)
            energy_j[rows, k] = sums.battery_j(
                truth["marginal_efficiency"][rows],
                truth["offset_w"][rows],
                truth["accessory_w"][rows],
                truth["regen_fraction"][rows],
                v.preset.max_regen_w,
            )
            tractive_kw[rows, k] = sums.tractive_kw
    # EPA's value: the true energy times exp(ε), as MPGe at the true charging efficiency (Eq. 3.21-3.22).
    distance_mi = np.array([c.distance_mi for c in cycles])
    measured_wh_per_mi = energy_j / J_PER_WH / distance_mi * np.exp(eps)
    mpge = WH_PER_GALLON_EQUIVALENT * eta_true[:, None] / measured_wh_per_mi
    vehicles = [
        replace(
            base[which[i]],
            vehicle_id=(f"epa-synthetic-{i}" if assumed[i] else f"synthetic-{i}"),  # "epa-": η assumed
            charge_efficiency=eta_assumed if assumed[i] else base[which[i]].charge_efficiency,
            epa_mpge=(("udds", float(mpge[i, 0])), ("hwfet", float(mpge[i, 1]))),
        )
        for i in range(TRIALS)
    ]
    duration_s = np.array([c.duration_s for c in cycles])
    battery_kw = energy_j / duration_s / 1000.0
    slope = (battery_kw[:, 1] - battery_kw[:, 0]) / (tractive_kw[:, 1] - tractive_kw[:, 0])
    truth["marginal_efficiency_net"] = 1.0 / slope
    truth["offset_net_kw"] = battery_kw[:, 0] - slope * tractive_kw[:, 0]
    result = fleet_uncertainty(vehicles, level=LEVEL, samples=SAMPLES, seed=SEED)
    return np.stack([truth[q] for q in QUANTITIES], axis=1), result, assumed


def test_almost_every_trial_has_intervals(trials):
    """A true parameter set in a corner of the plausible box can leave very few plausible exact fits for the
    noisy data (fewer than MIN_ACCEPTED kept draws even after the refinement): no intervals, counted as a miss."""
    _, result, _ = trials
    assert result.identified.mean() >= 0.99


@pytest.mark.parametrize("j", range(len(QUANTITIES)), ids=QUANTITIES)
def test_ninety_percent_intervals_cover_the_truth(trials, j):
    truth, result, _ = trials
    covered = (result.low[:, j] <= truth[:, j]) & (truth[:, j] <= result.high[:, j]) & result.identified
    assert covered.mean() == pytest.approx(LEVEL, abs=TOLERANCE), QUANTITIES[j]


def test_coverage_holds_with_and_without_the_charging_efficiency_band(trials):
    """Each half (600 trials, standard error 1.2 %) within 90 ± 4.5 % on average over the six quantities."""
    truth, result, assumed = trials
    covered = (result.low <= truth) & (truth <= result.high) & result.identified[:, None]
    for half in (assumed, ~assumed):
        assert covered[half].mean() == pytest.approx(LEVEL, abs=0.045)
