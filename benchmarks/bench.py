"""Speed benchmarks of willans_core and the dashboard, each figure with a ratio measured in the same run.

Run from the repository root::

    python benchmarks/bench.py                  # every case, ~1 s of timing each
    python benchmarks/bench.py --quick          # ~0.15 s each, for a smoke run
    python benchmarks/bench.py --only simulate_udds,autofit_*
    python benchmarks/bench.py --json artifacts/bench.json
    python benchmarks/bench.py --baseline 05fcc48   # this tree and another commit side by side (compare.py)
    python benchmarks/bench.py --list

Each case is warmed up, then timed call by call with ``time.perf_counter`` (wall) and
``time.process_time`` (CPU of this process, all threads), garbage collection off while timing,
repeated until its time budget is spent. The table gives the median and 90th percentile wall time,
the median CPU time, the target, and PASS/FAIL against the target on the median CPU time where it is
measured (wall time on a shared machine also counts waiting for other processes), else on wall time.

Ratios. An absolute time says little on a shared 2-core machine, so every core case names a
reference measured in the same run, and the ratio of CPU times is printed under it:

* ``numpy_*`` cases: the obvious per-second numpy implementation of the same model
  (benchmarks/baselines.py, independent code checked to agree with the core before timing);
* ``fastsim_udds``: NREL FASTSim's UDDS simulation of a BEV, when FASTSim is installed
  (``pip install fastsim``, or a separate environment named by ``WILLANS_FASTSIM_PYTHON``); it runs
  in a subprocess with ``RUST_BACKTRACE`` unset and reports CPU time; otherwise it says
  "not installed" and no ratio is printed;
* UI cases: the same measurement on a trivial Streamlit page (benchmarks/ui_cases.py).

Robustness. Every case has a timeout (``--timeout-scale`` stretches them on a loaded machine); a case
that fails or times out is reported as ERROR or TIMEOUT in the table and the others still run. The
exit status is 0 whenever the table was printed (``--strict``: 1 if a case failed or timed out), 2
for bad arguments.

Adding cases
------------
``CASES`` is a plain list of :class:`Case`. Append to it below the registration point, or put cases
in ``benchmarks/ui_cases.py`` / ``catalogue_cases.py``: each is imported after the core cases are
registered and may define ``register(cases)`` that appends to the list it is given. A case needing
expensive preparation passes ``setup=``: ``setup(settings)`` runs once, untimed, and returns the
callable to time; ``teardown=`` (or a ``close()`` method on that callable) runs afterwards. A case
that measures itself (a browser, a load test) passes ``collect=``, returning wall samples [s], or a
dict ``{"wall": [...], "cpu": [...], "notes": [...]}``. ``reference="name"`` and ``ratio=`` ("faster":
reference/case, or "cost": case/reference) give the same-run ratio. Cases with ``counted=False`` are
left out of the "N of M targets met" summary.
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import gc
import importlib
import json
import math
import os
import platform
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))
# Run as a script this module is __main__; alias it so ``from benchmarks.bench
# import CASES`` in ui_cases.py gets this very list, not a second copy.
if __name__ == "__main__":
    sys.modules.setdefault("benchmarks.bench", sys.modules[__name__])

import numpy as np  # noqa: E402

import benchmarks  # noqa: E402,F401 - this harness's package, cached before --root puts another tree first

#: The tree whose willans_core, ui and app.py are measured: this repository, or ``--root DIR``
#: (compare.py points it at another commit's files; the harness itself stays this one).
CODE_ROOT = REPO_ROOT

THESIS_BMW = "bmw-i3-2017"
BATCH_VEHICLES = 1000
BATCH_SEED = 20_240_601
SWEEP_POINTS = 10_000

_UNIT_SCALE = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


# --------------------------------------------------------------------------- framework


@dataclass(frozen=True)
class Settings:
    """How long to time each case."""

    quick: bool = False
    budget_s: float = 1.0  # timed seconds per case (warm-up not included)
    warmup_s: float = 0.1  # at least this long of warm-up calls
    min_runs: int = 20
    timeout_scale: float = 1.0  # stretches every case's timeout (a loaded machine)

    @classmethod
    def make(cls, quick: bool, timeout_scale: float = 1.0) -> Settings:
        if quick:
            return cls(quick=True, budget_s=0.15, warmup_s=0.02, min_runs=5, timeout_scale=timeout_scale)
        return cls(timeout_scale=timeout_scale)


@dataclass
class Case:
    """One benchmark: a zero-argument callable, its target and display unit.

    ``func`` is timed as is; or give ``setup(settings) -> callable`` to build
    it once, untimed. ``notes(result)`` returns extra lines printed under the
    row (and stored in the JSON). ``target_s=None`` means no target. After
    timing (also after an error) ``teardown()`` runs if given, else the timed
    callable's own ``close()`` if it has one: the place to stop a server or
    browser that ``setup`` started.
    """

    name: str
    func: Callable[[], object] | None = None
    target_s: float | None = None
    unit: str = "ms"
    description: str = ""
    setup: Callable[[Settings], Callable[[], object]] | None = None
    notes: Callable[[Result], list[str]] | None = None
    counted: bool = True
    group: str = "core"
    warmup: int = 3  # minimum warm-up calls (0 for cold-start cases)
    min_runs: int | None = None  # default from Settings
    max_runs: int = 1_000_000
    budget_s: float | None = None  # default from Settings
    teardown: Callable[[], object] | None = None  # run after timing, even on error
    # Samples measured by the case itself (e.g. latencies seen in a browser) [s], instead of timing a callable.
    collect: Callable[[Settings], list[float] | dict] | None = None
    #: Name of the case this one is compared with in the same run, and how: "faster" prints
    #: reference/this ("12x faster than ..."), "cost" prints this/reference ("= 3.1 x ...").
    reference: str | None = None
    ratio: str = "faster"
    #: Seconds before the case is abandoned and reported as TIMEOUT (None: from its budget).
    timeout_s: float | None = None
    #: Which statistic the target applies to: "median" or "p95" (a load test's tail).
    target_stat: str = "median"

    def timeout(self, settings: Settings) -> float:
        if self.timeout_s is not None:
            return self.timeout_s * settings.timeout_scale
        budget = self.budget_s if self.budget_s is not None else settings.budget_s
        return (120.0 + 20.0 * budget) * settings.timeout_scale

    def __post_init__(self):
        if self.unit not in _UNIT_SCALE:
            raise ValueError(f"case {self.name!r}: unit must be one of {', '.join(_UNIT_SCALE)}, got {self.unit!r}")
        if sum(x is not None for x in (self.func, self.setup, self.collect)) != 1:
            raise ValueError(f"case {self.name!r}: give exactly one of func=, setup= and collect=")


@dataclass
class Result:
    """Timings of one case (seconds)."""

    case: Case
    times_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    cpu_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    warmup_runs: int = 0
    setup_s: float = 0.0
    error: str | None = None
    timed_out: bool = False
    skipped: str | None = None  # why the case could not run here (e.g. "not installed"): not an error
    extra: list[str] = field(default_factory=list)
    ratio_lines: list[str] = field(default_factory=list)
    ratio_value: float | None = None

    @property
    def median_cpu_s(self) -> float:
        return float(np.median(self.cpu_s)) if self.ok and self.cpu_s.size else math.nan

    @property
    def compare_s(self) -> float:
        """The time ratios use: the median CPU time where measured, else the median wall time."""
        cpu = self.median_cpu_s
        return cpu if math.isfinite(cpu) and cpu > 0 else self.median_s

    @property
    def ok(self) -> bool:
        return self.error is None and self.times_s.size > 0

    @property
    def runs(self) -> int:
        return int(self.times_s.size)

    @property
    def median_s(self) -> float:
        return float(np.median(self.times_s)) if self.ok else math.nan

    @property
    def p10_s(self) -> float:
        return float(np.percentile(self.times_s, 10)) if self.ok else math.nan

    @property
    def p90_s(self) -> float:
        return float(np.percentile(self.times_s, 90)) if self.ok else math.nan

    @property
    def p95_s(self) -> float:
        return float(np.percentile(self.times_s, 95)) if self.ok else math.nan

    @property
    def passed(self) -> bool | None:
        """True/False against the target; None without a target or on error.

        On the median CPU time where it was measured (on a shared machine wall time also counts the
        waits for other processes; on an idle one the two agree for this single-threaded code), else on
        the median wall time, or on the p95 for a case whose target is on its tail (the load test).
        """
        if not self.ok or self.case.target_s is None:
            return None
        if self.case.target_stat == "p95":
            value = self.p95_s
        else:
            value = self.median_cpu_s if math.isfinite(self.median_cpu_s) else self.median_s
        return value <= self.case.target_s

    def as_dict(self) -> dict:
        c = self.case
        out = {
            "name": c.name,
            "group": c.group,
            "description": c.description,
            "unit": c.unit,
            "target_s": c.target_s,
            "counted": c.counted,
            "passed": self.passed,
            "error": self.error,
            "timed_out": self.timed_out,
            "skipped": self.skipped,
            "notes": self.extra,
            "reference": c.reference,
            "ratio": self.ratio_value,
            "ratio_notes": self.ratio_lines,
        }
        if self.ok:
            t = self.times_s
            out.update(
                runs=self.runs,
                warmup_runs=self.warmup_runs,
                setup_s=self.setup_s,
                median_s=self.median_s,
                p10_s=self.p10_s,
                p90_s=self.p90_s,
                min_s=float(t.min()),
                mean_s=float(t.mean()),
                max_s=float(t.max()),
                total_s=float(t.sum()),
                median_cpu_s=self.median_cpu_s,
            )
        return out


def measure(
    func: Callable[[], object],
    *,
    budget_s: float,
    min_runs: int,
    max_runs: int = 1_000_000,
    warmup: int = 3,
    warmup_s: float = 0.1,
    deadline: float | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Warm up, then time single calls of ``func`` until ``budget_s`` is spent.

    Returns the per-call wall times and CPU times [s] and the number of warm-up calls. ``deadline``
    (a ``time.perf_counter`` value) stops the timing early, keeping the calls made so far.
    """
    clock, cpu = time.perf_counter, time.process_time
    warm: list[float] = []
    start = clock()
    while len(warm) < warmup or (clock() - start < warmup_s and len(warm) < max(warmup, 1000)):
        t0 = clock()
        func()
        warm.append(clock() - t0)
    n_warm = len(warm)
    first, first_cpu = [], []
    if not warm:  # no warm-up asked for: one timed call gives the estimate
        c0, t0 = cpu(), clock()
        func()
        first, first_cpu = [clock() - t0], [cpu() - c0]
    # The median of the later warm-up calls: one slow call (first-call costs, a
    # busy machine) must not cut the number of timed runs.
    est = float(np.median(warm[len(warm) // 2 :])) if warm else first[0]
    runs = int(min(max_runs, max(min_runs, budget_s / max(est, 1e-9))))
    times = np.empty(runs)
    cpus = np.empty(runs)
    times[: len(first)] = first
    cpus[: len(first_cpu)] = first_cpu
    gc_was_on = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        hard_stop = clock() + 3.0 * budget_s  # guard against a bad estimate
        if deadline is not None:
            hard_stop = min(hard_stop, deadline)
        done = len(first)
        for i in range(done, runs):
            c0 = cpu()
            t0 = clock()
            func()
            t1 = clock()
            cpus[i] = cpu() - c0
            times[i] = t1 - t0
            done = i + 1
            if t1 > hard_stop and (done >= min_runs or (deadline is not None and t1 > deadline)):
                break
    finally:
        if gc_was_on:
            gc.enable()
    return times[:done], cpus[:done], n_warm


class CaseSkipped(Exception):
    """Raised by a case that cannot run on this machine (e.g. FASTSim not installed); shown, not an error."""


def _run_case_body(case: Case, settings: Settings, result: Result, deadline: float) -> None:
    func = None
    try:
        if case.collect is not None:
            got = case.collect(settings)
            if isinstance(got, dict):
                result.times_s = np.asarray(got.get("wall", []), dtype=float)
                result.cpu_s = np.asarray(got.get("cpu", []), dtype=float)
                result.extra += [str(line) for line in got.get("notes", [])]
            else:
                result.times_s = np.asarray(got, dtype=float)
            if case.notes is not None:
                result.extra += [str(line) for line in case.notes(result)]
            return
        t0 = time.perf_counter()
        func = case.func if case.setup is None else case.setup(settings)
        result.setup_s = time.perf_counter() - t0
        times, cpus, n_warm = measure(
            func,
            budget_s=case.budget_s if case.budget_s is not None else settings.budget_s,
            min_runs=case.min_runs if case.min_runs is not None else settings.min_runs,
            max_runs=case.max_runs,
            warmup=case.warmup,
            warmup_s=settings.warmup_s if case.warmup else 0.0,
            deadline=deadline,
        )
        result.times_s, result.cpu_s, result.warmup_runs = times, cpus, n_warm
        if case.notes is not None:
            result.extra += [str(line) for line in case.notes(result)]
    except CaseSkipped as exc:
        result.skipped = str(exc)
    except Exception as exc:  # noqa: BLE001 - a broken case is reported, the others still run
        result.error = f"{type(exc).__name__}: {exc}"
    finally:
        close = case.teardown or getattr(func, "close", None)
        if callable(close):
            try:
                close()
            except Exception as exc:  # noqa: BLE001
                result.extra.append(f"teardown failed: {type(exc).__name__}: {exc}")


def run_case(case: Case, settings: Settings) -> Result:
    """Run one case in a worker thread; past its timeout it is reported as TIMEOUT and left behind.

    The timing loop also stops itself at 80 % of the timeout with the calls it has, so a case that is
    only slow on a loaded machine still gives figures. A thread left behind is a daemon: it cannot keep
    the script from ending, and servers it started are stopped at exit (tests/browser_support.py).
    """
    result = Result(case=case)
    timeout = case.timeout(settings)
    deadline = time.perf_counter() + 0.8 * timeout
    worker = threading.Thread(
        target=_run_case_body, args=(case, settings, result, deadline), name=f"bench-{case.name}", daemon=True
    )
    worker.start()
    worker.join(timeout)
    if worker.is_alive():
        result.timed_out = True
        result.error = f"TIMEOUT: no result after {timeout:.0f} s (--timeout-scale stretches the limit)"
        result.times_s, result.cpu_s = np.empty(0), np.empty(0)
    return result


def fmt_time(seconds: float | None, unit: str) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "-"
    value = seconds / _UNIT_SCALE[unit]
    digits = 0 if value >= 100 else 1 if value >= 10 else 2
    return f"{value:.{digits}f} {unit}"


# --------------------------------------------------------------------------- core cases


def _core():
    """Import the core lazily, so ``--help`` and bad flags do not pay for it."""
    from willans_core import cycles, fitting, netline, sensitivity, simulation, vehicles

    return cycles, fitting, netline, sensitivity, simulation, vehicles


def _baselines():
    from benchmarks import baselines

    return baselines


def _setup_simulate(settings: Settings):
    cycles, _, _, _, simulation, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    cycle = cycles.load_cycle("udds")
    return lambda: simulation.simulate(vehicle, cycle)


def _setup_numpy_udds(settings: Settings):
    """The per-step numpy baseline of simulate_udds: one vehicle, one cycle, the Wh/mi."""
    cycles, _, _, _, simulation, vehicles = _core()
    b = _baselines()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    cycle = cycles.load_cycle("udds")
    ca, va, pa = b.cycle_arrays(cycle), b.vehicle_row(vehicle), b.params_row(vehicle.preset)
    b.check_close(
        "numpy_udds",
        b.battery_wh_per_mi(ca, va, pa),
        simulation.simulate(vehicle, cycle).energies.battery_net_wh_per_mi,
    )
    return lambda: b.battery_wh_per_mi(ca, va, pa)


def _setup_python_loop_udds(settings: Settings):
    cycles, _, _, _, simulation, vehicles = _core()
    b = _baselines()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    cycle = cycles.load_cycle("udds")
    ca, va, pa = b.cycle_arrays(cycle), b.vehicle_row(vehicle), b.params_row(vehicle.preset)
    b.check_close(
        "python_loop_udds",
        b.python_loop_battery_j(ca, va, pa),
        simulation.simulate(vehicle, cycle).energies.battery_net_j,
    )
    return lambda: b.python_loop_battery_j(ca, va, pa)


def _setup_model_net_line(settings: Settings):
    _, _, netline, _, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    return lambda: netline.model_net_line(vehicle)


def _setup_numpy_net_line(settings: Settings):
    cycles, _, netline, _, _, vehicles = _core()
    b = _baselines()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    cs = [b.cycle_arrays(cycles.load_cycle(c)) for c in ("udds", "hwfet")]
    va, pa = b.vehicle_row(vehicle), b.params_row(vehicle.preset)
    line = netline.model_net_line(vehicle)
    b.check_close("numpy_net_line", b.net_line(cs, va, pa), [line.marginal_efficiency_net, line.offset_net_kw])
    return lambda: b.net_line(cs, va, pa)


def _setup_net_lines_both(settings: Settings):
    _, _, netline, _, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)

    def both():
        return netline.epa_net_line(vehicle), netline.model_net_line(vehicle)

    return both


def _notes_net_lines_both(result: Result) -> list[str]:
    verdict = "meets" if result.median_s <= 200e-6 else "misses"
    return [f"EPA + model lines together {verdict} the 200 us figure (model line alone is the counted case)"]


def jittered_vehicles(n: int = BATCH_VEHICLES, seed: int = BATCH_SEED):
    """``n`` vehicles: the eight thesis vehicles in turn, mass and road load jittered.

    Mass ±5 % (1 sigma), each road-load coefficient ±10 %, clipped to ±3
    sigma; each keeps its parent's preset. Fixed seed, so every run sees the
    same fleet.
    """
    *_, vehicles = _core()
    parents = vehicles.all_vehicles()
    rng = np.random.default_rng(seed)
    mass = np.clip(rng.normal(1.0, 0.05, n), 0.85, 1.15)
    road = np.clip(rng.normal(1.0, 0.10, (n, 3)), 0.70, 1.30)
    fleet = []
    for i in range(n):
        p = parents[i % len(parents)]
        fleet.append(
            dataclasses.replace(
                p,
                vehicle_id=f"{p.vehicle_id}-j{i}",
                test_mass_kg=p.test_mass_kg * mass[i],
                a_lbf=p.a_lbf * road[i, 0],
                b_lbf_per_mph=p.b_lbf_per_mph * road[i, 1],
                c_lbf_per_mph2=p.c_lbf_per_mph2 * road[i, 2],
            )
        )
    return fleet


def _batch_pair():
    cycles, *_ = _core()
    return (cycles.load_cycle("udds"), cycles.load_cycle("hwfet"))


def _setup_batch_arrays(settings: Settings):
    _, _, _, _, simulation, _ = _core()
    fleet = jittered_vehicles()
    arrays = {**simulation.vehicle_arrays(fleet), **simulation.params_arrays([v.preset for v in fleet])}
    pair = _batch_pair()
    # Sanity: the batch agrees with one-at-a-time simulate (checked once, untimed).
    for cycle in pair:
        batch = simulation.simulate_arrays(cycle, **arrays).battery_net_j
        for i in (0, 7, len(fleet) - 1):
            one = float(simulation.simulate(fleet[i], cycle).energies.battery_net_j)
            if not math.isclose(float(batch[i]), one, rel_tol=1e-9):
                raise AssertionError(f"batch and simulate disagree for vehicle {i} on {cycle.cycle_id}")

    def run():
        return [simulation.simulate_arrays(cycle, **arrays) for cycle in pair]

    return run


def _fleet_rows(fleet):
    b = _baselines()
    vrows = [b.vehicle_row(v) for v in fleet]
    prows = [b.params_row(v.preset) for v in fleet]
    vehicles = {k: np.array([r[k] for r in vrows]) for k in vrows[0]}
    params = {k: np.array([r[k] for r in prows]) for k in prows[0]}
    return vehicles, params


def _setup_numpy_batch(settings: Settings):
    """Per-step numpy for the same 1000 vehicles on UDDS + HWFET: (1000, N) arrays, then the weighted sum."""
    _, _, _, _, simulation, _ = _core()
    b = _baselines()
    fleet = jittered_vehicles()
    pair = _batch_pair()
    cs = [b.cycle_arrays(c) for c in pair]
    vehicles, params = _fleet_rows(fleet)
    got = b.fleet(cs, vehicles, params)
    for cycle, energy in zip(pair, got, strict=True):
        want = [float(simulation.simulate(fleet[i], cycle).energies.battery_net_j) for i in (0, 7, len(fleet) - 1)]
        b.check_close("numpy_batch_1000", energy[[0, 7, len(fleet) - 1]], want)
    return lambda: b.fleet(cs, vehicles, params)


def _notes_batch(result: Result) -> list[str]:
    vc = 2 * BATCH_VEHICLES
    return [f"{vc / result.median_s:,.0f} vehicle-cycles per second ({result.median_s / vc * 1e6:.2f} us each)"]


def _setup_batch_objects(settings: Settings):
    _, _, _, _, simulation, _ = _core()
    fleet = jittered_vehicles()
    pair = _batch_pair()
    return lambda: [simulation.simulate_batch(fleet, cycle) for cycle in pair]


def _setup_numpy_udds_hwfet(settings: Settings):
    """Per-step numpy UDDS + HWFET of one vehicle: the unit in which a fit's cost is counted."""
    cycles, _, _, _, _, vehicles = _core()
    b = _baselines()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    cs = [b.cycle_arrays(cycles.load_cycle(c)) for c in ("udds", "hwfet")]
    va, pa = b.vehicle_row(vehicle), b.params_row(vehicle.preset)
    return lambda: [b.per_step(**c, **va, **pa) for c in cs]


def _setup_autofit_bmw(settings: Settings):
    _, fitting, _, _, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    return lambda: fitting.autofit(vehicle, with_family=False)


_AUTOFIT_EACH: dict[str, float] = {}


def _setup_autofit_slowest(settings: Settings):
    """Time each of the eight briefly, then hand the slowest to the full measurement.

    The pick is on each vehicle's fastest call of the short pass: the minimum
    is the least disturbed by other load on the machine.
    """
    _, fitting, _, _, _, vehicles = _core()
    _AUTOFIT_EACH.clear()
    funcs = {}
    for v in vehicles.all_vehicles():
        funcs[v.vehicle_id] = lambda v=v: fitting.autofit(v, with_family=False)
        times, _cpu, _ = measure(
            funcs[v.vehicle_id],
            budget_s=settings.budget_s / 4,
            min_runs=max(3, settings.min_runs // 2),
            warmup=2,
            warmup_s=0.0,
        )
        _AUTOFIT_EACH[v.vehicle_id] = float(times.min())
    slowest = max(_AUTOFIT_EACH, key=_AUTOFIT_EACH.get)
    return funcs[slowest]


def _notes_autofit_slowest(result: Result) -> list[str]:
    if not _AUTOFIT_EACH:
        return []
    slowest = max(_AUTOFIT_EACH, key=_AUTOFIT_EACH.get)
    each = ", ".join(f"{vid} {t * 1e3:.1f}" for vid, t in sorted(_AUTOFIT_EACH.items(), key=lambda kv: -kv[1]))
    return [f"slowest is {slowest}; fastest call of each in a short pass [ms]: {each}"]


def _setup_family(settings: Settings):
    _, fitting, _, _, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    return lambda: fitting.exact_fit_family(vehicle)


def _setup_numpy_family(settings: Settings):
    """The 100 x 100 (ME, RF) family step by step: 10,000 parameter sets x N steps per cycle, then the 2x2 solve."""
    cycles, fitting, netline, _, _, vehicles = _core()
    b = _baselines()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    family = fitting.exact_fit_family(vehicle)
    cs = [b.cycle_arrays(cycles.load_cycle(c)) for c in ("udds", "hwfet")]
    va, pa = b.vehicle_row(vehicle), b.params_row(vehicle.preset)
    targets = [p.battery_kw for p in netline.epa_points(vehicle)]
    me, rf = np.asarray(family.marginal_efficiency), np.asarray(family.regen_fraction)
    off, acc = b.exact_fit_family(cs, va, pa, targets, me, rf)
    b.check_close("numpy_family offset", off, family.offset_w, rel=1e-8)
    b.check_close("numpy_family accessory", acc, family.accessory_w, rel=1e-8)
    return lambda: b.exact_fit_family(cs, va, pa, targets, me, rf)


def _setup_sweep(settings: Settings):
    _, _, _, sensitivity, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    values = np.linspace(0.6, 1.0, SWEEP_POINTS)
    return lambda: sensitivity.sweep(vehicle, "marginal_efficiency", values)


def _setup_numpy_sweep(settings: Settings):
    """10,000 ME values step by step on the sweep's cycles (UDDS, HWFET): the battery energy of each."""
    cycles, _, _, sensitivity, _, vehicles = _core()
    b = _baselines()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    values = np.linspace(0.6, 1.0, SWEEP_POINTS)
    cycle_objs = [cycles.load_cycle(c) for c in ("udds", "hwfet")]
    cs = [b.cycle_arrays(c) for c in cycle_objs]
    va, pa = b.vehicle_row(vehicle), b.params_row(vehicle.preset)
    s = sensitivity.sweep(vehicle, "marginal_efficiency", values[[0, 4321, -1]])
    for c, obj in zip(cs, cycle_objs, strict=True):
        got = b.grid(c, va, pa, "me", values[[0, 4321, -1]]) / obj.duration_s / 1000.0
        b.check_close("numpy_sweep", got, s.battery_kw[obj.cycle_id])
    return lambda: [b.grid(c, va, pa, "me", values) for c in cs]


def _collect_fastsim(settings: Settings):
    from benchmarks import fastsim_case

    return fastsim_case.collect(settings)


CASES: list[Case] = [
    Case(
        "simulate_udds",
        setup=_setup_simulate,
        target_s=50e-6,
        unit="us",
        description="simulate(bmw-i3-2017, UDDS), cycle loaded once outside timing",
        reference="numpy_udds",
    ),
    Case(
        "numpy_udds",
        setup=_setup_numpy_udds,
        unit="us",
        description="baseline: the same UDDS run as plain per-second numpy (benchmarks/baselines.py)",
        counted=False,
        group="baseline",
    ),
    Case(
        "python_loop_udds",
        setup=_setup_python_loop_udds,
        unit="ms",
        description="baseline: the same UDDS run as a Python for-loop over the 1,369 steps",
        counted=False,
        group="baseline",
        reference="numpy_udds",
        ratio="cost",
    ),
    Case(
        "fastsim_udds",
        collect=_collect_fastsim,
        unit="ms",
        description="NREL FASTSim: UDDS simulation of a BEV (subprocess, RUST_BACKTRACE unset, CPU time)",
        counted=False,
        group="baseline",
        reference="simulate_udds",
        ratio="cost",
        timeout_s=600.0,
    ),
    Case(
        "model_net_line",
        setup=_setup_model_net_line,
        target_s=200e-6,
        unit="us",
        description="netline.model_net_line(bmw-i3-2017), City + Highway",
        reference="numpy_net_line",
    ),
    Case(
        "numpy_net_line",
        setup=_setup_numpy_net_line,
        unit="us",
        description="baseline: UDDS + HWFET per second in numpy, then the line through the two points",
        counted=False,
        group="baseline",
    ),
    Case(
        "net_lines_both",
        setup=_setup_net_lines_both,
        target_s=None,
        unit="us",
        description="netline.epa_net_line + model_net_line(bmw-i3-2017), City + Highway",
        notes=_notes_net_lines_both,
        counted=False,
        reference="numpy_net_line",
    ),
    Case(
        "batch_1000",
        setup=_setup_batch_arrays,
        target_s=20e-3,
        unit="ms",
        description=f"simulate_arrays: {BATCH_VEHICLES} jittered vehicles on UDDS + HWFET (arrays built outside timing)",
        notes=_notes_batch,
        reference="numpy_batch_1000",
    ),
    Case(
        "numpy_batch_1000",
        setup=_setup_numpy_batch,
        unit="ms",
        description=f"baseline: the same {BATCH_VEHICLES} vehicles per second in numpy, (1000, N) arrays",
        counted=False,
        group="baseline",
    ),
    Case(
        "batch_1000_objects",
        setup=_setup_batch_objects,
        target_s=None,
        unit="ms",
        description=f"simulate_batch: the same {BATCH_VEHICLES} Vehicle objects on UDDS + HWFET (stacking included)",
        notes=_notes_batch,
        counted=False,
        reference="numpy_batch_1000",
    ),
    Case(
        "numpy_udds_hwfet",
        setup=_setup_numpy_udds_hwfet,
        unit="us",
        description="baseline: one vehicle on UDDS + HWFET per second in numpy (the unit of a fit's cost)",
        counted=False,
        group="baseline",
    ),
    Case(
        "autofit_bmw",
        setup=_setup_autofit_bmw,
        target_s=20e-3,
        unit="ms",
        description="fitting.autofit(bmw-i3-2017, with_family=False)",
        reference="numpy_udds_hwfet",
        ratio="cost",
    ),
    Case(
        "autofit_slowest",
        setup=_setup_autofit_slowest,
        target_s=20e-3,
        unit="ms",
        description="fitting.autofit(with_family=False), the slowest of the eight thesis vehicles",
        notes=_notes_autofit_slowest,
        reference="numpy_udds_hwfet",
        ratio="cost",
    ),
    Case(
        "exact_fit_family",
        setup=_setup_family,
        target_s=20e-3,
        unit="ms",
        description="fitting.exact_fit_family(bmw-i3-2017), 100 x 100 (ME, RF) grid",
        reference="numpy_family",
    ),
    Case(
        "numpy_family",
        setup=_setup_numpy_family,
        unit="ms",
        description="baseline: the same grid per second in numpy (10,000 sets x N steps x 2 cycles), 2x2 solve",
        counted=False,
        group="baseline",
    ),
    Case(
        "sweep_10k",
        setup=_setup_sweep,
        target_s=5e-3,
        unit="ms",
        description=f"sensitivity.sweep(bmw-i3-2017, marginal_efficiency, {SWEEP_POINTS:,} points in 0.6-1.0)",
        reference="numpy_sweep",
    ),
    Case(
        "numpy_sweep",
        setup=_setup_numpy_sweep,
        unit="ms",
        description=f"baseline: {SWEEP_POINTS:,} ME values per second in numpy on UDDS + HWFET",
        counted=False,
        group="baseline",
    ),
]

# --------------------------------------------------------------------------- registration point
# More cases: CASES.append(Case(...)) here, or in benchmarks/ui_cases.py (see the module doc).

UI_CASES_FILE = Path(__file__).with_name("ui_cases.py")
#: Extra case files, imported in this order when present (each may define ``register(cases)``).
EXTRA_CASE_MODULES = ("ui_cases", "catalogue_cases", "uncertainty_cases", "tune_cases", "logs_cases", "logs_page_cases")


def load_extra_cases() -> str | None:
    """Import benchmarks/ui_cases.py and benchmarks/catalogue_cases.py if present; return an error line if one fails."""
    errors = []
    for name in EXTRA_CASE_MODULES:
        if not Path(__file__).with_name(f"{name}.py").exists():
            continue
        try:
            module = importlib.import_module(f"benchmarks.{name}")
            register = getattr(module, "register", None)
            if callable(register):
                register(CASES)
        except Exception as exc:  # noqa: BLE001 - the core cases still run
            errors.append(f"benchmarks/{name}.py not loaded: {type(exc).__name__}: {exc}")
    return "; ".join(errors) or None


# --------------------------------------------------------------------------- environment and report


def environment() -> dict:
    env: dict = {
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "executable": sys.executable,
        "platform": platform.platform(),
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
    }
    if hasattr(os, "sched_getaffinity"):
        env["cpus_usable"] = len(os.sched_getaffinity(0))
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                env["cpu_model"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        env["numpy_blas"] = f"{blas.get('name', '?')} {blas.get('version', '')}".strip()
    except Exception:  # noqa: BLE001 - informational only
        pass
    if hasattr(os, "getloadavg"):
        env["load_avg"] = [round(x, 2) for x in os.getloadavg()]
    names = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    threads = {k: os.environ.get(k) for k in names}
    threads.update({k: v for k, v in os.environ.items() if k.startswith("OPENBLAS")})
    env["thread_env"] = threads
    try:
        rev = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        if rev.returncode == 0:
            env["git"] = rev.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return env


def print_environment(env: dict, settings: Settings) -> None:
    print("Willans EV Lab benchmarks")
    print(f"  python     {env['python']} ({env['executable']})")
    print(f"  numpy      {env['numpy']}" + (f", BLAS {env['numpy_blas']}" if "numpy_blas" in env else ""))
    cpus = f"{env['cpu_count']} logical" + (f", {env['cpus_usable']} usable" if "cpus_usable" in env else "")
    print(f"  CPUs       {cpus}" + (f" ({env['cpu_model']})" if "cpu_model" in env else ""))
    threads = ", ".join(f"{k}={'(unset)' if v is None else v}" for k, v in env["thread_env"].items())
    print(f"  threads    {threads}")
    print(f"  platform   {env['platform']}")
    if "load_avg" in env:
        load = env["load_avg"]
        busy = load[0] > 0.5 * (env.get("cpus_usable") or env["cpu_count"] or 1)
        print(
            f"  load avg   {load[0]:g} {load[1]:g} {load[2]:g} (1/5/15 min)"
            + ("  <- machine busy: timings will be noisy, compare p10" if busy else "")
        )
    if "git" in env:
        print(f"  git        {env['git']}")
    mode = "quick" if settings.quick else "full"
    print(
        f"  timing     {mode}: ~{settings.budget_s:g} s per case after >= {settings.warmup_s:g} s warm-up, "
        f">= {settings.min_runs} runs, time.perf_counter (wall) and time.process_time (CPU) per call, "
        f"gc off while timing; timeouts x{settings.timeout_scale:g}"
    )
    print()


HEADER = f"{'case':<20} {'median':>10} {'p90':>10} {'CPU med':>10} {'runs':>7} {'target':>9}  result"


def status_of(r: Result) -> str:
    c = r.case
    if r.timed_out:
        return "TIMEOUT"
    if r.skipped is not None:
        return "skipped"
    if r.error is not None:
        return "ERROR"
    if r.passed is None:
        return "info"
    return ("PASS" if r.passed else "FAIL") + ("" if c.counted else " (not counted)")


def compute_ratios(results: list[Result]) -> None:
    """Fill each result's same-run ratio against its reference case (CPU medians where measured)."""
    by_name = {r.case.name: r for r in results}
    for r in results:
        ref_name = r.case.reference
        if ref_name is None:
            continue
        r.ratio_lines, r.ratio_value = [], None
        ref = by_name.get(ref_name)
        if ref is None:
            r.ratio_lines.append(f"vs {ref_name}: not run")
            continue
        if ref.skipped is not None or r.skipped is not None:
            why = ref.skipped if ref.skipped is not None else r.skipped
            r.ratio_lines.append(f"vs {ref_name}: no ratio ({why})")
            continue
        if not (r.ok and ref.ok):
            r.ratio_lines.append(f"vs {ref_name}: no ratio ({'this case' if not r.ok else ref_name} has no result)")
            continue
        basis = "CPU" if math.isfinite(r.median_cpu_s) and math.isfinite(ref.median_cpu_s) else "wall"
        mine, theirs = r.compare_s, ref.compare_s
        if r.case.ratio == "cost":
            value = mine / theirs
            text = f"costs {value:,.2f}x {ref_name} ({basis} time, same run)"
        else:
            value = theirs / mine
            shown = f"{value:,.1f}" if value >= 10 else f"{value:.2f}"
            text = f"{shown}x faster than {ref_name} ({basis} time, same run)"
        r.ratio_value = value
        r.ratio_lines.append(text)


def print_row(r: Result) -> None:
    c = r.case
    target = fmt_time(c.target_s, c.unit) if c.target_s is not None else "-"
    print(
        f"{c.name:<20} {fmt_time(r.median_s, c.unit):>10} {fmt_time(r.p90_s, c.unit):>10} "
        f"{fmt_time(r.median_cpu_s, c.unit):>10} {r.runs:>7} {target:>9}  {status_of(r)}"
    )
    if c.description:
        print(f"    {c.description}")
    for line in r.extra + r.ratio_lines:
        print(f"    {line}")
    if r.skipped is not None:
        print(f"    {r.skipped}")
    if r.error is not None:
        print(f"    {r.error}")
    sys.stdout.flush()


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def parse_args(argv=None) -> argparse.Namespace:
    parser = _Parser(
        prog="bench.py",
        description="Time willans_core (and registered UI cases) against the project's speed targets.",
    )
    parser.add_argument("--quick", action="store_true", help="short timing budget per case (smoke run)")
    parser.add_argument("--json", metavar="PATH", type=Path, help="also write the results as JSON to PATH")
    parser.add_argument(
        "--only",
        metavar="NAME,...",
        help="comma-separated case names to run (shell-style wildcards allowed, e.g. 'autofit_*'); "
        "the reference of each selected case runs too",
    )
    parser.add_argument("--list", action="store_true", help="list the registered cases and exit")
    parser.add_argument(
        "--timeout-scale",
        metavar="X",
        type=float,
        default=1.0,
        help="multiply every case's timeout by X (0.1-100; e.g. 3 on a heavily loaded machine)",
    )
    parser.add_argument("--strict", action="store_true", help="exit 1 if a case failed or timed out")
    parser.add_argument(
        "--root",
        metavar="DIR",
        type=Path,
        help="measure the willans_core, ui and app.py in DIR (another checkout) with this harness",
    )
    parser.add_argument(
        "--baseline",
        metavar="REF",
        help="measure this tree and git REF side by side in one run (see benchmarks/compare.py)",
    )
    args = parser.parse_args(argv)
    if not 0.1 <= args.timeout_scale <= 100:
        parser.error(f"--timeout-scale {args.timeout_scale:g} is out of range; allowed 0.1 to 100")
    if args.root is not None and not (args.root / "willans_core").is_dir():
        parser.error(f"--root {args.root}: no willans_core folder there")
    args.parser = parser
    return args


def select(cases: list[Case], only: str | None, parser: argparse.ArgumentParser) -> list[Case]:
    if only is None:
        return list(cases)
    patterns = [p.strip() for p in only.split(",") if p.strip()]
    if not patterns:
        parser.error("--only needs at least one case name")
    names = [c.name for c in cases]
    unknown = [p for p in patterns if not fnmatch.filter(names, p)]
    if unknown:
        parser.error(f"--only: unknown case {', '.join(map(repr, unknown))}; known: {', '.join(names)}")
    wanted = {c.name for c in cases if any(fnmatch.fnmatchcase(c.name, p) for p in patterns)}
    while True:  # and the references of those, to the end of the chain
        more = {c.reference for c in cases if c.name in wanted and c.reference} - wanted
        if not more:
            break
        wanted |= more
    return [c for c in cases if c.name in wanted]


def references_first(cases: list[Case]) -> list[Case]:
    """The cases in their order, except that each case's reference runs before it (its ratio is then known)."""
    by_name = {c.name: c for c in cases}
    out: list[Case] = []
    seen: set[str] = set()

    def visit(c: Case) -> None:
        if c.name in seen:
            return
        seen.add(c.name)
        if c.reference in by_name:
            visit(by_name[c.reference])
        out.append(c)

    for c in cases:
        visit(c)
    return out


def use_root(root: Path | None) -> None:
    """Measure another tree's code: its folder goes first on sys.path (the harness modules are already loaded)."""
    global CODE_ROOT
    if root is None:
        return
    CODE_ROOT = root.resolve()
    sys.path.insert(0, str(CODE_ROOT))


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.baseline is not None:
        from benchmarks import compare

        return compare.main(
            ["--ref", args.baseline]
            + (["--only", args.only] if args.only else [])
            + (["--quick"] if args.quick else [])
            + (["--json", str(args.json)] if args.json else [])
            + ["--timeout-scale", str(args.timeout_scale)]
        )
    use_root(args.root)
    extra_error = load_extra_cases()
    names = [c.name for c in CASES]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        print(f"bench.py: error: duplicate case names {', '.join(dupes)}", file=sys.stderr)
        return 1
    if args.list:
        for c in CASES:
            target = fmt_time(c.target_s, c.unit) if c.target_s is not None else "-"
            ref = f" (vs {c.reference})" if c.reference else ""
            print(f"{c.name:<20} {c.group:<8} target {target:<9} {c.description}{ref}")
        if extra_error:
            print(extra_error)
        return 0
    cases = select(CASES, args.only, args.parser)
    settings = Settings.make(args.quick, args.timeout_scale)
    env = environment()
    env["code_root"] = str(CODE_ROOT)
    print_environment(env, settings)
    if CODE_ROOT != REPO_ROOT:
        print(f"  measuring the code in {CODE_ROOT} with the harness in {REPO_ROOT}\n")
    if extra_error:
        print(extra_error + "\n")
    cases = references_first(cases)
    results: list[Result] = []
    print(HEADER)
    print("-" * len(HEADER))
    for case in cases:
        result = run_case(case, settings)
        results.append(result)
        compute_ratios(results)
        print_row(result)
    compute_ratios(results)
    counted = [r for r in results if r.case.counted and r.case.target_s is not None]
    met = sum(1 for r in counted if r.passed)
    errors = [r for r in results if r.error is not None]
    print("-" * len(HEADER))
    missed = [r.case.name for r in counted if not r.passed]
    summary = f"{met} of {len(counted)} targets met"
    print(summary + (f" (missed: {', '.join(missed)})" if missed else ""))
    if errors:
        print(f"{len(errors)} case(s) failed or timed out: {', '.join(r.case.name for r in errors)}")
    ratios = [r for r in results if r.ratio_value is not None]
    if ratios:
        print("same-run ratios:")
        for r in ratios:
            print(f"  {r.case.name:<20} {r.ratio_lines[-1]}")
    if args.json is not None:
        payload = {
            "environment": env,
            "settings": dataclasses.asdict(settings),
            "cases": [r.as_dict() for r in results],
            "summary": {
                "met": met,
                "counted": len(counted),
                "missed": missed,
                "errors": [r.case.name for r in errors],
                "timed_out": [r.case.name for r in results if r.timed_out],
            },
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2, default=_json_default) + "\n", encoding="utf-8")
        print(f"results written to {args.json}")
    return 1 if (errors and args.strict) else 0


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


if __name__ == "__main__":
    sys.exit(main())
