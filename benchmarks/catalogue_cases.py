"""EPA catalogue cases for benchmarks/bench.py (imported through its registration point).

``fleet_catalogue``: :func:`willans_core.fleet.fleet_results` on the whole catalogue, i.e. for
every vehicle a UDDS and an HWFET simulation, the EPA net Willans line and the auto-fit (the same
rule and grid as ``fitting.autofit``). Target: 1 s. The catalogue's vehicles are loaded once,
untimed; ``fleet_catalogue_load`` (for information) times that load from the CSV.
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

#: Simulated cycles per vehicle in fleet_results: UDDS and HWFET.
CYCLES_PER_VEHICLE = 2
_STATE: dict = {}


def _setup_fleet(settings):
    from willans_core import catalogue_vehicles, fleet_results

    vehicles = catalogue_vehicles()
    result = fleet_results(vehicles)  # warm caches and check, untimed
    _STATE.update(vehicles=len(vehicles), counts=result.counts())
    return lambda: fleet_results(vehicles)


def _notes_fleet(result) -> list[str]:
    from benchmarks.bench import FASTSIM_REFERENCE_S

    n = _STATE.get("vehicles", 0)
    vc = CYCLES_PER_VEHICLE * n
    counts = _STATE.get("counts", {})
    per_vc = result.median_s / vc
    return [
        f"{n} vehicles x {CYCLES_PER_VEHICLE} cycles = {vc} vehicle-cycles: {vc / result.median_s:,.0f} vehicle-cycles "
        f"per second ({per_vc * 1e6:.0f} us each, net line and auto-fit included)",
        f"vs NREL FASTSim ~{FASTSIM_REFERENCE_S * 1e3:g} ms per cycle (reference figure, not measured here; "
        f"simulation only): {FASTSIM_REFERENCE_S / per_vc:,.0f}x faster",
        f"fits: {counts.get('plausible_exact', '?')} plausible exact, {counts.get('without_plausible_exact', '?')} without",
    ]


def _setup_load(settings):
    from willans_core import catalogue

    def load():
        catalogue._load.cache_clear()
        catalogue._vehicles.cache_clear()
        return catalogue.catalogue_vehicles()

    return load


def register(cases) -> None:
    """Append the catalogue cases to bench.py's list."""
    from benchmarks.bench import Case

    cases.append(
        Case(
            "fleet_catalogue",
            setup=_setup_fleet,
            target_s=1.0,
            unit="ms",
            description="fleet.fleet_results(): every EPA catalogue vehicle, UDDS + HWFET, EPA net line, auto-fit",
            notes=_notes_fleet,
            group="core",
            warmup=1,
            min_runs=5,
        )
    )
    cases.append(
        Case(
            "fleet_catalogue_load",
            setup=_setup_load,
            target_s=None,
            unit="ms",
            description="catalogue.catalogue_vehicles() from the CSV (caches cleared): every row as a validated Vehicle",
            counted=False,
            group="core",
        )
    )
