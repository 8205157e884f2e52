"""Speed benchmarks of willans_core against the project's targets.

Run from the repository root::

    python benchmarks/bench.py                  # every case, ~1 s of timing each
    python benchmarks/bench.py --quick          # ~0.15 s each, for a smoke run
    python benchmarks/bench.py --only simulate_udds,autofit_*
    python benchmarks/bench.py --json artifacts/bench.json
    python benchmarks/bench.py --list

Each case is warmed up, then timed call by call with ``time.perf_counter``
(garbage collection off while timing, as ``timeit`` does), repeated until
its time budget is spent. The table gives the median and the 10th/90th
percentiles of the single-call times, the target, and PASS/FAIL against
the target on the median. The benchmark reports, it does not gate: the
exit status is 0 when targets are missed (1 only if a case crashed,
2 for bad arguments).

Adding cases
------------
``CASES`` is a plain list of :class:`Case`. Append to it below the
registration point, or put UI cases in ``benchmarks/ui_cases.py``: if that
file exists it is imported after the core cases are registered and may
either append at import time::

    from benchmarks.bench import CASES, Case
    CASES.append(Case("tune_rerun", rerun_tune_page, 0.2, "ms", group="ui"))

or define ``register(cases)`` that appends to the list it is given. A case
needing expensive preparation (starting an AppTest, a browser) passes
``setup=`` instead of ``func=``: ``setup(settings)`` runs once, untimed, and
returns the callable to time; ``teardown=`` (or a ``close()`` method on that
callable) runs afterwards to stop what setup started. Slow cases (cold start) can set ``warmup=0``
and ``min_runs``. Cases with ``counted=False`` are shown for information and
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

#: NREL FASTSim 3.1, one UDDS run of a BEV: the figure given to the project
#: for comparison [s]. It is a reference figure, not measured by this script.
FASTSIM_REFERENCE_S = 25e-3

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

    @classmethod
    def make(cls, quick: bool) -> Settings:
        return cls(quick=True, budget_s=0.15, warmup_s=0.02, min_runs=5) if quick else cls()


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
    collect: Callable[[Settings], list[float]] | None = None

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
    warmup_runs: int = 0
    setup_s: float = 0.0
    error: str | None = None
    extra: list[str] = field(default_factory=list)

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
    def passed(self) -> bool | None:
        """True/False against the target on the median; None without a target or on error."""
        if not self.ok or self.case.target_s is None:
            return None
        return self.median_s <= self.case.target_s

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
            "notes": self.extra,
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
) -> tuple[np.ndarray, int]:
    """Warm up, then time single calls of ``func`` until ``budget_s`` is spent.

    Returns the per-call times [s] and the number of warm-up calls.
    """
    clock = time.perf_counter
    warm: list[float] = []
    start = clock()
    while len(warm) < warmup or (clock() - start < warmup_s and len(warm) < max(warmup, 1000)):
        t0 = clock()
        func()
        warm.append(clock() - t0)
    n_warm = len(warm)
    first = []
    if not warm:  # no warm-up asked for: one timed call gives the estimate
        t0 = clock()
        func()
        first = [clock() - t0]
    # The median of the later warm-up calls: one slow call (first-call costs, a
    # busy machine) must not cut the number of timed runs.
    est = float(np.median(warm[len(warm) // 2 :])) if warm else first[0]
    runs = int(min(max_runs, max(min_runs, budget_s / max(est, 1e-9))))
    times = np.empty(runs)
    times[: len(first)] = first
    gc_was_on = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        hard_stop = clock() + 3.0 * budget_s  # guard against a bad estimate
        done = len(first)
        for i in range(done, runs):
            t0 = clock()
            func()
            t1 = clock()
            times[i] = t1 - t0
            done = i + 1
            if t1 > hard_stop and done >= min_runs:
                break
    finally:
        if gc_was_on:
            gc.enable()
    return times[:done], n_warm


def run_case(case: Case, settings: Settings) -> Result:
    result = Result(case=case)
    func = None
    try:
        if case.collect is not None:
            result.times_s = np.asarray(case.collect(settings), dtype=float)
            if case.notes is not None:
                result.extra = [str(line) for line in case.notes(result)]
            return result
        t0 = time.perf_counter()
        func = case.func if case.setup is None else case.setup(settings)
        result.setup_s = time.perf_counter() - t0
        times, n_warm = measure(
            func,
            budget_s=case.budget_s if case.budget_s is not None else settings.budget_s,
            min_runs=case.min_runs if case.min_runs is not None else settings.min_runs,
            max_runs=case.max_runs,
            warmup=case.warmup,
            warmup_s=settings.warmup_s if case.warmup else 0.0,
        )
        result.times_s, result.warmup_runs = times, n_warm
        if case.notes is not None:
            result.extra = [str(line) for line in case.notes(result)]
    except Exception as exc:  # noqa: BLE001 - a broken case is reported, the others still run
        result.error = f"{type(exc).__name__}: {exc}"
    finally:
        close = case.teardown or getattr(func, "close", None)
        if callable(close):
            try:
                close()
            except Exception as exc:  # noqa: BLE001
                result.extra.append(f"teardown failed: {type(exc).__name__}: {exc}")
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


def _setup_simulate(settings: Settings):
    cycles, _, _, _, simulation, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    cycle = cycles.load_cycle("udds")
    return lambda: simulation.simulate(vehicle, cycle)


def _notes_simulate(result: Result) -> list[str]:
    ratio = FASTSIM_REFERENCE_S / result.median_s
    return [
        f"vs NREL FASTSim 3.1 reference figure ~{FASTSIM_REFERENCE_S * 1e3:g} ms per UDDS run of a BEV "
        f"(the figure given to us, not measured here): {ratio:,.0f}x faster"
    ]


def _setup_model_net_line(settings: Settings):
    _, _, netline, _, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    return lambda: netline.model_net_line(vehicle)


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


def _setup_batch_arrays(settings: Settings):
    cycles, _, _, _, simulation, _ = _core()
    fleet = jittered_vehicles()
    arrays = {**simulation.vehicle_arrays(fleet), **simulation.params_arrays([v.preset for v in fleet])}
    pair = (cycles.load_cycle("udds"), cycles.load_cycle("hwfet"))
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


def _notes_batch(result: Result) -> list[str]:
    vc = 2 * BATCH_VEHICLES
    return [f"{vc / result.median_s:,.0f} vehicle-cycles per second ({result.median_s / vc * 1e6:.2f} us each)"]


def _setup_batch_objects(settings: Settings):
    cycles, _, _, _, simulation, _ = _core()
    fleet = jittered_vehicles()
    pair = (cycles.load_cycle("udds"), cycles.load_cycle("hwfet"))
    return lambda: [simulation.simulate_batch(fleet, cycle) for cycle in pair]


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
        times, _ = measure(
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
    slowest = max(_AUTOFIT_EACH, key=_AUTOFIT_EACH.get)
    each = ", ".join(f"{vid} {t * 1e3:.1f}" for vid, t in sorted(_AUTOFIT_EACH.items(), key=lambda kv: -kv[1]))
    return [f"slowest is {slowest}; fastest call of each in a short pass [ms]: {each}"]


def _setup_family(settings: Settings):
    _, fitting, _, _, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    return lambda: fitting.exact_fit_family(vehicle)


def _setup_sweep(settings: Settings):
    _, _, _, sensitivity, _, vehicles = _core()
    vehicle = vehicles.load_vehicle(THESIS_BMW)
    values = np.linspace(0.6, 1.0, SWEEP_POINTS)
    return lambda: sensitivity.sweep(vehicle, "marginal_efficiency", values)


CASES: list[Case] = [
    Case(
        "simulate_udds",
        setup=_setup_simulate,
        target_s=50e-6,
        unit="us",
        description="simulate(bmw-i3-2017, UDDS), cycle loaded once outside timing",
        notes=_notes_simulate,
    ),
    Case(
        "model_net_line",
        setup=_setup_model_net_line,
        target_s=200e-6,
        unit="us",
        description="netline.model_net_line(bmw-i3-2017), City + Highway",
    ),
    Case(
        "net_lines_both",
        setup=_setup_net_lines_both,
        target_s=None,
        unit="us",
        description="netline.epa_net_line + model_net_line(bmw-i3-2017), City + Highway",
        notes=_notes_net_lines_both,
        counted=False,
    ),
    Case(
        "batch_1000",
        setup=_setup_batch_arrays,
        target_s=20e-3,
        unit="ms",
        description=f"simulate_arrays: {BATCH_VEHICLES} jittered vehicles on UDDS + HWFET (arrays built outside timing)",
        notes=_notes_batch,
    ),
    Case(
        "batch_1000_objects",
        setup=_setup_batch_objects,
        target_s=None,
        unit="ms",
        description=f"simulate_batch: the same {BATCH_VEHICLES} Vehicle objects on UDDS + HWFET (stacking included)",
        notes=_notes_batch,
        counted=False,
    ),
    Case(
        "autofit_bmw",
        setup=_setup_autofit_bmw,
        target_s=20e-3,
        unit="ms",
        description="fitting.autofit(bmw-i3-2017, with_family=False)",
    ),
    Case(
        "autofit_slowest",
        setup=_setup_autofit_slowest,
        target_s=20e-3,
        unit="ms",
        description="fitting.autofit(with_family=False), the slowest of the eight thesis vehicles",
        notes=_notes_autofit_slowest,
    ),
    Case(
        "exact_fit_family",
        setup=_setup_family,
        target_s=20e-3,
        unit="ms",
        description="fitting.exact_fit_family(bmw-i3-2017), 100 x 100 (ME, RF) grid",
    ),
    Case(
        "sweep_10k",
        setup=_setup_sweep,
        target_s=5e-3,
        unit="ms",
        description=f"sensitivity.sweep(bmw-i3-2017, marginal_efficiency, {SWEEP_POINTS:,} points in 0.6-1.0)",
    ),
]

# --------------------------------------------------------------------------- registration point
# More cases: CASES.append(Case(...)) here, or in benchmarks/ui_cases.py (see the module doc).

UI_CASES_FILE = Path(__file__).with_name("ui_cases.py")
#: Extra case files, imported in this order when present (each may define ``register(cases)``).
EXTRA_CASE_MODULES = ("ui_cases", "catalogue_cases", "uncertainty_cases")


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
        f">= {settings.min_runs} runs, time.perf_counter per call, gc off while timing"
    )
    print()


HEADER = f"{'case':<20} {'median':>10} {'p10':>10} {'p90':>10} {'runs':>8} {'target':>9}  result"


def print_row(r: Result) -> None:
    c = r.case
    target = fmt_time(c.target_s, c.unit) if c.target_s is not None else "-"
    if r.error is not None:
        status = "ERROR"
    elif r.passed is None:
        status = "info"
    else:
        status = ("PASS" if r.passed else "FAIL") + ("" if c.counted else " (not counted)")
    print(
        f"{c.name:<20} {fmt_time(r.median_s, c.unit):>10} {fmt_time(r.p10_s, c.unit):>10} "
        f"{fmt_time(r.p90_s, c.unit):>10} {r.runs:>8} {target:>9}  {status}"
    )
    if c.description:
        print(f"    {c.description}")
    for line in r.extra:
        print(f"    {line}")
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
        help="comma-separated case names to run (shell-style wildcards allowed, e.g. 'autofit_*')",
    )
    parser.add_argument("--list", action="store_true", help="list the registered cases and exit")
    args = parser.parse_args(argv)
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
    return [c for c in cases if any(fnmatch.fnmatchcase(c.name, p) for p in patterns)]


def main(argv=None) -> int:
    args = parse_args(argv)
    extra_error = load_extra_cases()
    names = [c.name for c in CASES]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        print(f"bench.py: error: duplicate case names {', '.join(dupes)}", file=sys.stderr)
        return 1
    if args.list:
        for c in CASES:
            target = fmt_time(c.target_s, c.unit) if c.target_s is not None else "-"
            print(f"{c.name:<20} {c.group:<6} target {target:<9} {c.description}")
        if extra_error:
            print(extra_error)
        return 0
    cases = select(CASES, args.only, args.parser)
    settings = Settings.make(args.quick)
    env = environment()
    print_environment(env, settings)
    if extra_error:
        print(extra_error + "\n")
    print(HEADER)
    print("-" * len(HEADER))
    results = []
    for case in cases:
        result = run_case(case, settings)
        results.append(result)
        print_row(result)
    counted = [r for r in results if r.case.counted and r.case.target_s is not None]
    met = sum(1 for r in counted if r.passed)
    errors = [r for r in results if r.error is not None]
    print("-" * len(HEADER))
    missed = [r.case.name for r in counted if not r.passed]
    summary = f"{met} of {len(counted)} targets met"
    print(summary + (f" (missed: {', '.join(missed)})" if missed else ""))
    if args.json is not None:
        payload = {
            "environment": env,
            "settings": dataclasses.asdict(settings),
            "fastsim_reference_s": FASTSIM_REFERENCE_S,
            "cases": [r.as_dict() for r in results],
            "summary": {"met": met, "counted": len(counted), "missed": missed, "errors": [r.case.name for r in errors]},
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
        print(f"results written to {args.json}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
