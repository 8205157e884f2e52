"""EPA catalogue cases for benchmarks/bench.py (imported through its registration point).

``fleet_catalogue``: :func:`willans_core.fleet.fleet_results` on the whole catalogue, i.e. for
every vehicle a UDDS and an HWFET simulation, the EPA net Willans line and the auto-fit (the same
rule and grid as ``fitting.autofit``). Target: 1.5 s CPU for the MY2011-2024 catalogue (442
vehicles). ``fleet_catalogue_previous`` times the same call, in the same run, on the catalogue as it
was before MY2024 was added (314 vehicles, MY2011-2023: the file at commit ``c061ce6`` when git can
show it, else the build on the MY2011-2023 extract alone, 312 vehicles), and the ratio of the two is
printed under ``fleet_catalogue``. The catalogue's vehicles are loaded once, untimed;
``fleet_catalogue_load`` (for information) times that load from the CSV.
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

#: Simulated cycles per vehicle in fleet_results: UDDS and HWFET.
CYCLES_PER_VEHICLE = 2
#: The last commit whose catalogue ends with MY2023 (314 vehicles).
PREVIOUS_COMMIT = "c061ce6"
_STATE: dict = {}


def _previous_catalogue() -> tuple[Path, str]:
    """The catalogue before MY2024 as a CSV file, and where it came from."""
    import subprocess
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="willans-previous-catalogue-"))
    out = folder / "epa_catalogue.csv"
    try:
        shown = subprocess.run(
            ["git", "show", f"{PREVIOUS_COMMIT}:assets/vehicles/epa_catalogue.csv"],
            cwd=REPO_ROOT,
            capture_output=True,
            timeout=60,
            check=True,
        )
        out.write_bytes(shown.stdout)
        return out, f"the shipped file at {PREVIOUS_COMMIT}"
    except (OSError, subprocess.SubprocessError):
        from willans_core import catalogue_build as cb

        cb.run(folder, defaults=False, fueleconomy=cb.DEFAULT_FUELECONOMY[:1])
        return out, "built from the MY2011-2023 extract alone"


def _setup_previous(settings):
    from willans_core import catalogue, fleet_results

    path, origin = _previous_catalogue()
    vehicles = catalogue._vehicles(0.88, path)
    fleet_results(vehicles)  # warm caches and check, untimed
    _STATE.update(previous=len(vehicles), previous_origin=origin)
    return lambda: fleet_results(vehicles)


def _notes_previous(result) -> list[str]:
    n = _STATE.get("previous", 0)
    return [f"{n} vehicles (MY2011-2023), {_STATE.get('previous_origin', '?')}"] if n and result.ok else []


def _setup_fleet(settings):
    from willans_core import catalogue_vehicles, fleet_results

    vehicles = catalogue_vehicles()
    result = fleet_results(vehicles)  # warm caches and check, untimed
    _STATE.update(vehicles=len(vehicles), counts=result.counts())
    return lambda: fleet_results(vehicles)


def _notes_fleet(result) -> list[str]:
    n = _STATE.get("vehicles", 0)
    vc = CYCLES_PER_VEHICLE * n
    counts = _STATE.get("counts", {})
    if not n or not result.ok:
        return []
    per_vc = result.median_s / vc
    return [
        f"{n} vehicles x {CYCLES_PER_VEHICLE} cycles = {vc} vehicle-cycles: {vc / result.median_s:,.0f} vehicle-cycles "
        f"per second ({per_vc * 1e6:.0f} us each, net line and auto-fit included)",
        f"fits: {counts.get('plausible_exact', '?')} plausible exact, {counts.get('without_plausible_exact', '?')} without",
    ]


def _setup_numpy_fleet(settings):
    """Per-second numpy of the same catalogue vehicles on UDDS + HWFET: the simulations alone, no fit."""
    import numpy as np

    from benchmarks import baselines as b
    from willans_core import catalogue, load_cycle, simulate

    vehicles = catalogue.catalogue_vehicles()
    cycles = [load_cycle("udds"), load_cycle("hwfet")]
    cs = [b.cycle_arrays(c) for c in cycles]
    vrows = [b.vehicle_row(v) for v in vehicles]
    prows = [b.params_row(v.preset) for v in vehicles]
    va = {k: np.array([r[k] for r in vrows]) for k in vrows[0]}
    pa = {k: np.array([r[k] for r in prows]) for k in prows[0]}
    got = b.fleet(cs, va, pa)
    for cycle, energy in zip(cycles, got, strict=True):
        b.check_close(
            "numpy_fleet",
            energy[[0, -1]],
            [float(simulate(vehicles[i], cycle).energies.battery_net_j) for i in (0, -1)],
        )
    return lambda: b.fleet(cs, va, pa)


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
            target_s=1.5,
            unit="ms",
            description="fleet.fleet_results(): every EPA catalogue vehicle, UDDS + HWFET, EPA net line, auto-fit",
            notes=_notes_fleet,
            group="core",
            warmup=1,
            min_runs=5,
            reference="fleet_catalogue_previous",
            ratio="cost",
        )
    )
    cases.append(
        Case(
            "fleet_catalogue_previous",
            setup=_setup_previous,
            target_s=None,
            unit="ms",
            description="the same fleet_results() on the catalogue before MY2024 (MY2011-2023), for the ratio",
            notes=_notes_previous,
            counted=False,
            group="core",
            warmup=1,
            min_runs=5,
        )
    )
    cases.append(
        Case(
            "numpy_fleet",
            setup=_setup_numpy_fleet,
            target_s=None,
            unit="ms",
            description="baseline: the catalogue's simulations alone (UDDS + HWFET, no net line, no fit) per second in numpy",
            counted=False,
            group="baseline",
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
