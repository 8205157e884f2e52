"""Uncertainty cases for benchmarks/bench.py (imported through its registration point).

``fleet_uncertainty_catalogue``: the whole-catalogue fleet run with uncertainty, as
``python -m willans_core fleet --uncertainty`` does it: :func:`willans_core.fleet.fleet_results`
(net lines and auto-fits) and :func:`willans_core.uncertainty.fleet_uncertainty` (posterior intervals
of every vehicle from the measured EPA test-to-test spread, default draws and seed). Target: 10 s. ``fit_uncertainty_model_x`` (for information): one vehicle's intervals with the default
40,000 draws, the Tune page's computation.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

_STATE: dict = {}


def _setup_fleet(settings):
    from willans_core import catalogue, fleet, uncertainty

    vehicles = catalogue.catalogue_vehicles()

    def run():
        fits = fleet.fleet_results(vehicles)
        return fits, uncertainty.fleet_uncertainty(fits.vehicles, fits=fits)  # intervals holding the fits, as the CLI

    run()  # warm caches, untimed
    cpu = time.process_time()
    wall = time.perf_counter()
    _, result = run()  # one more untimed run, for its CPU time
    _STATE.update(
        vehicles=len(vehicles),
        identified=int(result.identified.sum()),
        samples=result.samples,
        cpu_s=time.process_time() - cpu,
        wall_s=time.perf_counter() - wall,
    )
    return run


def _notes_fleet(result) -> list[str]:
    n = _STATE.get("vehicles", 0)
    return [
        f"{n} vehicles x {_STATE.get('samples', '?')} draws each; intervals for {_STATE.get('identified', '?')} "
        "(the others have too few plausible exact fits within the spread)",
        f"{result.median_s / max(n, 1) * 1e3:.1f} ms per vehicle, fit and uncertainty together",
        f"CPU time of one run {_STATE.get('cpu_s', float('nan')):.2f} s against {_STATE.get('wall_s', float('nan')):.2f} s "
        "wall: on a shared machine the difference is time spent waiting for a core",
    ]


def _setup_one(settings):
    from willans_core import load_vehicle, uncertainty

    vehicle = load_vehicle("tesla-model-x-lr-2019")
    uncertainty.fit_uncertainty(vehicle)
    return lambda: uncertainty.fit_uncertainty(vehicle)


def register(cases) -> None:
    """Append the uncertainty cases to bench.py's list."""
    from benchmarks.bench import Case

    cases.append(
        Case(
            "fleet_uncertainty_catalogue",
            setup=_setup_fleet,
            target_s=10.0,
            unit="s",
            description="fleet_results() + fleet_uncertainty(): every EPA catalogue vehicle with 90 % intervals",
            notes=_notes_fleet,
            group="core",
            warmup=0,
            min_runs=3,
            budget_s=1.0,
        )
    )
    cases.append(
        Case(
            "fit_uncertainty_model_x",
            setup=_setup_one,
            target_s=None,
            unit="ms",
            description="uncertainty.fit_uncertainty(): Tesla Model X, 40,000 draws",
            counted=False,
            group="core",
        )
    )
