"""The library keeps its promises: every public function of willans_core, given adversarial but
well-typed input, returns a trustworthy result or raises one of the project's errors (``WillansError``) or
TypeError, never a numpy, csv or ZeroDivision error.

Hypothesis runs derandomised (the same examples on every run and machine: the "willans-fuzz" profile below),
so a failure here is reproducible and the suite is never flaky. Degenerate inputs named in the issue have
their own tests with the message they must give.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import willans_core
from willans_core import (
    HARD_LIMITS,
    TUNED_PARAMETERS,
    CycleDataError,
    FitError,
    MissingDataError,
    ParameterError,
    PowertrainParams,
    UnknownIdError,
    WillansError,
    autofit,
    custom_vehicle,
    cycle_from_csv,
    cycle_ids,
    epa_net_line,
    exact_fit_family,
    fit_line,
    load_cycle,
    load_vehicle,
    model_net_line,
    search_vehicles,
    simulate,
    simulate_batch,
)
from willans_core import errors as errors_mod
from willans_core.netline import NetPoint

ROOT = Path(__file__).resolve().parents[1]

settings.register_profile(
    "willans-fuzz",
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
FUZZ = settings.get_profile("willans-fuzz")

BMW = load_vehicle("bmw-i3-2017")
#: Every error the library may raise on purpose, plus TypeError for an argument of the wrong kind.
ALLOWED = (WillansError, TypeError)

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


def near(low: float, high: float):
    """Mostly values in [low, high] (so the success paths run), sometimes anything at all, edges included."""
    return st.one_of(st.floats(low, high), st.floats(low, high), st.sampled_from([low, high, 0.0, -0.0]), any_float)


cycle_id = st.sampled_from([*cycle_ids(), "UDDS", "", "udds ", "../udds", "nycc"]) | st.text(max_size=12)
cycles = st.one_of(
    st.sampled_from([("udds", "hwfet"), ("hwfet", "udds"), ("udds", "hwfet", "us06"), ("us06-city", "us06-highway")]),
    st.lists(cycle_id, min_size=0, max_size=4).map(tuple),
)
locks = st.one_of(
    st.dictionaries(st.sampled_from(TUNED_PARAMETERS), near(0.0, 1.0), max_size=2),
    st.dictionaries(st.sampled_from([*TUNED_PARAMETERS, "cutoff_mps", "bogus"]), any_float, max_size=5),
)
grades = st.one_of(st.just(0.0), near(-30.0, 30.0))


def _call(fn, *args, **kwargs):
    """Run ``fn``; return its result, or None if it raised an allowed error. Any other error fails the test."""
    try:
        result = fn(*args, **kwargs)
    except ALLOWED as exc:
        assert str(exc), f"{type(exc).__name__} without a message"
        event(f"{fn.__name__}: {type(exc).__name__}")  # --hypothesis-show-statistics shows the mix
        return None
    event(f"{fn.__name__}: returned")
    return result


# ---- the error types ---------------------------------------------------------------------------------------------


def test_every_project_error_shares_one_base_and_input_errors_are_value_errors():
    for name in ("CycleDataError", "ParameterError", "UnknownIdError", "MissingDataError", "AssetError", "FitError"):
        cls = getattr(errors_mod, name)
        assert issubclass(cls, WillansError), name
        assert getattr(willans_core, name) is cls, f"{name} is exported"
    for cls in (CycleDataError, ParameterError, UnknownIdError, MissingDataError):
        assert issubclass(cls, ValueError)


def test_no_measured_epa_energy_is_a_missing_data_error():
    with pytest.raises(MissingDataError, match="no measured EPA energy on cycle 'nycc'"):
        autofit(BMW, cycles=("udds", "nycc"))
    with pytest.raises(MissingDataError):
        epa_net_line(BMW, ("udds", "nycc"))


# ---- degenerate inputs: a FitError or ParameterError that says what to change --------------------------------------


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: autofit(BMW, cycles=("udds", "udds")), FitError, "each cycle may appear once.*'udds' is given twice"),
        (lambda: exact_fit_family(BMW, cycles=("hwfet", "hwfet")), FitError, "given twice"),
        (lambda: epa_net_line(BMW, ("udds", "udds")), FitError, "given twice"),
        (lambda: autofit(BMW, cycles=("udds",)), FitError, "at least 2 different cycles"),
        (lambda: exact_fit_family(BMW, cycles=("udds", "hwfet", "us06")), FitError, "exactly 2 different cycles"),
        (
            lambda: autofit(BMW, locks={n: getattr(BMW.preset, n) for n in TUNED_PARAMETERS}),
            FitError,
            "all 4 parameters are locked.*unlock at least one",
        ),
        (lambda: autofit(BMW, grade_pct=math.nan), ParameterError, "grade_pct = nan is not a finite number"),
        (lambda: autofit(BMW, grade_pct=1e6), ParameterError, "grade_pct = 1000000.0 is out of range"),
        (lambda: autofit(BMW, preferred_regen_fraction=5.0), ParameterError, "preferred_regen_fraction"),
        (lambda: simulate(BMW, load_cycle("udds"), grade_pct=math.inf), ParameterError, "grade_pct"),
        (lambda: autofit(BMW, cycles="udds,hwfet"), TypeError, "sequence of cycle ids"),
        (lambda: simulate("bmw-i3-2017", load_cycle("udds")), TypeError, "vehicle must be a Vehicle"),
        (
            lambda: fit_line([NetPoint(cycle="a", tractive_kw=math.nan, battery_kw=1.0), _pt("b", 2.0, 3.0)]),
            FitError,
            "finite powers",
        ),
        (lambda: fit_line([_pt("a", 1.0, 5.0), _pt("b", 2.0, 5.0)]), FitError, "battery power must change"),
        (lambda: fit_line([_pt("a", 1.0, 1e308), _pt("b", 2.0, -1e308)]), FitError, "no usable line"),
    ],
)
def test_degenerate_input_says_what_to_change(call, error, match):
    with pytest.raises(error, match=match):
        call()


def _pt(cycle, x, y):
    return NetPoint(cycle=cycle, tractive_kw=x, battery_kw=y)


def test_a_cycle_that_does_not_move_cannot_be_fitted(monkeypatch):
    """A zero-distance cycle has no energy per mile: the fit refuses it by name (checked at the entry point)."""
    from willans_core import guards

    still = cycle_from_csv("time_s,speed_mph\n0,0\n1,0\n2,0\n", name="standing")
    real = guards.load_cycle
    monkeypatch.setattr(guards, "load_cycle", lambda cid: still if cid == "hwfet" else real(cid))
    with pytest.raises(FitError, match="'hwfet' covers no distance"):
        autofit(BMW)


# ---- hypothesis over the public API ---------------------------------------------------------------------------------


@settings(FUZZ, max_examples=60)
@given(cycles=cycles, locks=locks, grade=grades, rf=near(0.0, 1.0))
def test_autofit_raises_only_project_errors(cycles, locks, grade, rf):
    result = _call(
        autofit, BMW, cycles=cycles, locks=locks, grade_pct=grade, preferred_regen_fraction=rf, with_family=False
    )
    if result is not None:
        assert all(math.isfinite(v) for v in result.residual_pct.values())
        assert all(math.isfinite(getattr(result.params, n)) for n in TUNED_PARAMETERS)


@settings(FUZZ, max_examples=40)
@given(cycles=cycles, grade=grades, me=st.lists(near(0.6, 1.0), min_size=1, max_size=3))
def test_exact_fit_family_raises_only_project_errors(cycles, grade, me):
    family = _call(exact_fit_family, BMW, cycles=cycles, grade_pct=grade, marginal_efficiency=me)
    if family is not None:
        assert np.isfinite(family.offset_w).all() and np.isfinite(family.accessory_w).all()


@settings(FUZZ, max_examples=200)
@given(st.lists(st.tuples(any_float, any_float), min_size=0, max_size=5))
def test_fit_line_returns_a_finite_line_or_a_fit_error(xy):
    line = _call(fit_line, [NetPoint(cycle=f"c{i}", tractive_kw=x, battery_kw=y) for i, (x, y) in enumerate(xy)])
    if line is not None:
        assert math.isfinite(line.slope) and line.slope != 0 and math.isfinite(line.offset_net_kw)
        assert math.isfinite(line.marginal_efficiency_net)


@settings(FUZZ, max_examples=40)
@given(cycles=cycles, grade=grades)
def test_net_lines_raise_only_project_errors(cycles, grade):
    for fn in (epa_net_line, model_net_line):
        line = _call(fn, BMW, cycles=cycles, grade_pct=grade)
        if line is not None:
            assert math.isfinite(line.slope) and math.isfinite(line.offset_net_kw)


@settings(FUZZ, max_examples=120)
@given(
    a=near(-50.0, 500.0),
    b=near(-5.0, 10.0),
    c=near(0.0, 1.0),
    mass=near(300.0, 10_000.0),
    city=near(10.0, 500.0),
    highway=near(10.0, 500.0),
    eff=near(0.5, 1.0),
    name=st.text(max_size=100),
)
def test_custom_vehicles_and_their_simulation_raise_only_project_errors(a, b, c, mass, city, highway, eff, name):
    vehicle = _call(
        custom_vehicle,
        name=name,
        test_mass_kg=mass,
        a_lbf=a,
        b_lbf_per_mph=b,
        c_lbf_per_mph2=c,
        city_mpge=city,
        highway_mpge=highway,
        charge_efficiency=eff,
    )
    if vehicle is None:
        return
    result = _call(simulate, vehicle, load_cycle("udds"))
    if result is not None:
        assert math.isfinite(float(result.energies.battery_wh_per_mi["net"]))
    _call(autofit, vehicle, with_family=False)


@settings(FUZZ, max_examples=60)
@given(values=st.fixed_dictionaries({n: near(*HARD_LIMITS[n]) for n in TUNED_PARAMETERS}), grade=grades)
def test_parameters_and_simulate_raise_only_project_errors(values, grade):
    params = _call(PowertrainParams, **values)
    if params is None:
        return
    result = _call(simulate, BMW, load_cycle("hwfet"), params, grade_pct=grade)
    if result is not None:
        assert math.isfinite(float(result.energies.battery_wh_per_mi["net"]))
    _call(simulate_batch, [BMW], load_cycle("hwfet"), [params], grade_pct=grade)


csv_cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet=st.characters(codec="utf-8"), max_size=8),
    st.sampled_from(["", " ", "1e400", "-0", "1_0", "0x10", "1,5", '"', "\x00", "nan", "١٢"]),
)


@settings(FUZZ, max_examples=150)
@given(
    header=st.sampled_from(["time_s,speed_mph", "t;v (km/h)", "time\tspeed m/s", "time_s,speed", "x,y", ""]),
    rows=st.lists(st.tuples(csv_cell, csv_cell), max_size=8),
    sep=st.sampled_from([",", ";", "\t"]),
    as_bytes=st.booleans(),
)
def test_cycle_csv_reader_raises_only_cycle_data_errors(header, rows, sep, as_bytes):
    data = "\n".join([header, *(sep.join(r) for r in rows)])
    try:
        cycle = cycle_from_csv(data.encode("utf-8", "surrogatepass") if as_bytes else data, name="fuzz.csv")
    except CycleDataError as exc:
        assert str(exc).startswith("fuzz.csv")
        return
    assert np.isfinite(cycle.speed_mps).all() and (np.diff(cycle.time_s) > 0).all()


@settings(FUZZ, max_examples=60)
@given(text=st.text(max_size=60), limit=st.one_of(st.none(), st.integers(-5, 400)))
def test_lookups_raise_only_project_errors(text, limit):
    _call(load_vehicle, text)
    _call(load_cycle, text)
    found = _call(search_vehicles, text, limit=limit)
    if found is not None and limit is not None:
        assert len(found) <= limit


# ---- the CSV reader and long fields ---------------------------------------------------------------------------------


def test_a_field_longer_than_the_csv_limit_is_refused_with_one_line():
    data = "time_s,speed_mph\n0," + "1" * 200_000 + "\n1,2\n"
    with pytest.raises(CycleDataError, match=r"line 2: a field is longer than \d+ characters"):
        cycle_from_csv(data, name="long.csv")


def test_a_long_field_under_the_limit_is_read_and_quoted_short():
    number = "0." + "0" * 100_000 + "1"  # a 100,002-character number, under the csv module's 131,072 limit
    cycle = cycle_from_csv(f"time_s,speed_mph\n0,{number}\n1,2\n", name="longish.csv")
    assert cycle.speed_mps[0] == pytest.approx(0.0)
    with pytest.raises(CycleDataError) as info:
        cycle_from_csv("time_s,speed_mph\n0," + "x" * 100_000 + "\n1,2\n", name="bad.csv")
    assert len(str(info.value)) < 200, "the message quotes the bad field shortened"


def test_the_cli_refuses_a_too_long_field_with_exit_2_and_one_line(tmp_path):
    path = tmp_path / "long.csv"
    path.write_text("time_s,speed_mph\n0," + "1" * 200_000 + "\n1,2\n")
    run = subprocess.run(
        [sys.executable, "-m", "willans_core", "simulate", "--vehicle", "bmw-i3-2017", "--cycle", str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "field is longer than" in lines[0] and "Traceback" not in run.stderr
