"""NREL FASTSim side by side with simulate_udds: an optional extra of benchmarks/bench.py.

FASTSim is not a dependency of the project. The case looks for it in this order:

1. ``WILLANS_FASTSIM_PYTHON``: a Python interpreter (e.g. a separate venv) that can ``import fastsim``;
2. this interpreter, if ``fastsim`` is importable here.

Otherwise the case is reported as "not installed" and no ratio is printed. With FASTSim found, a
subprocess (environment without ``RUST_BACKTRACE``, which makes FASTSim several times slower) loads
a battery-electric vehicle and the UDDS cycle that ship with FASTSim, then times ``SimDrive.walk()``
call by call with ``time.process_time`` (CPU) and ``time.perf_counter`` (wall). Building the
``SimDrive`` (a copy of vehicle and cycle) is outside the timing, which favours FASTSim; the
willans_core side (``simulate_udds``) includes everything after loading the cycle.

Install for a run, e.g.::

    python -m venv /tmp/fastsim-venv && /tmp/fastsim-venv/bin/pip install fastsim
    WILLANS_FASTSIM_PYTHON=/tmp/fastsim-venv/bin/python python benchmarks/bench.py --only simulate_udds,fastsim_udds
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

#: FASTSim's own vehicle files: a plain BEV (no thermal model) first, the case's figure; the Bolt,
#: one of the thesis's eight vehicles, with FASTSim's thermal model, as a note.
VEHICLES = ("2022_Renault_Zoe_ZE50_R135.yaml", "2020 Chevrolet Bolt EV thrml.yaml")

_SCRIPT = r"""
import json, sys, time
import fastsim as fsim
runs, budget = int(sys.argv[1]), float(sys.argv[2])
cyc = fsim.Cycle.from_resource("udds.csv")
out = {"version": getattr(fsim, "__version__", "?"), "vehicles": {}}
for name in sys.argv[3:]:
    veh = fsim.Vehicle.from_resource(name)
    for _ in range(3):  # warm-up
        fsim.SimDrive(veh, cyc).walk()
    wall, cpu = [], []
    started = time.perf_counter()
    while len(wall) < runs or (time.perf_counter() - started < budget and len(wall) < 2000):
        sd = fsim.SimDrive(veh, cyc)
        c0, t0 = time.process_time(), time.perf_counter()
        sd.walk()
        t1, c1 = time.perf_counter(), time.process_time()
        wall.append(t1 - t0)
        cpu.append(c1 - c0)
    out["vehicles"][name] = {"wall": wall, "cpu": cpu}
print(json.dumps(out))
"""


def fastsim_python() -> str | None:
    configured = os.environ.get("WILLANS_FASTSIM_PYTHON")
    if configured:
        return configured
    if importlib.util.find_spec("fastsim") is not None:
        return sys.executable
    return None


def collect(settings) -> dict:
    from benchmarks.bench import CaseSkipped

    python = fastsim_python()
    if python is None:
        raise CaseSkipped(
            "FASTSim not installed: pip install fastsim (or set WILLANS_FASTSIM_PYTHON to a Python that has it)"
        )
    env = {k: v for k, v in os.environ.items() if k != "RUST_BACKTRACE"}
    runs = 5 if settings.quick else 20
    budget = settings.budget_s
    proc = subprocess.run(
        [python, "-c", _SCRIPT, str(runs), str(budget), *VEHICLES],
        capture_output=True,
        text=True,
        env=env,
        timeout=300 * settings.timeout_scale,
    )
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        if "No module named 'fastsim'" in (proc.stderr or ""):
            raise CaseSkipped(f"FASTSim not installed for {python}")
        raise RuntimeError(f"FASTSim run failed (exit {proc.returncode}): {tail[0][:300]}")
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    main = data["vehicles"][VEHICLES[0]]
    notes = [f"FASTSim {data['version']} ({python}), RUST_BACKTRACE unset; vehicle {VEHICLES[0]}"]
    if "RUST_BACKTRACE" in os.environ:
        notes.append(f"(RUST_BACKTRACE={os.environ['RUST_BACKTRACE']} in this shell was removed for the subprocess)")
    for name in VEHICLES[1:]:
        other = data["vehicles"][name]
        cpu = sorted(other["cpu"])[len(other["cpu"]) // 2]
        notes.append(f"{name}: median CPU {cpu * 1e3:.2f} ms per UDDS walk")
    return {"wall": main["wall"], "cpu": main["cpu"], "notes": notes}
