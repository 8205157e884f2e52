"""Bad input on every path: loaders, model, parameter files, assets (issue #6).

Property tests: any bytes or text given as a cycle file either load as a valid
cycle or raise CycleDataError; random valid vehicles, cycles and parameters
always give finite numbers. Hand-written cases cover the nasty files.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ui import export
from willans_core import (
    AssetError,
    CycleDataError,
    ParameterError,
    PowertrainParams,
    custom_vehicle,
    cycle_from_csv,
    load_vehicle,
    simulate,
)
from willans_core import cycles as cycles_mod
from willans_core import vehicles as vehicles_mod
from willans_core.cycles import MAX_SAMPLES

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _assert_valid_cycle(cycle) -> None:
    assert cycle.time_s.size >= 2
    assert np.all(np.diff(cycle.time_s) > 0)
    assert np.all(np.isfinite(cycle.speed_mps)) and np.all(cycle.speed_mps >= 0)
    assert math.isfinite(cycle.distance_m)


@FAST
@given(st.binary(max_size=2000))
def test_any_bytes_load_or_raise_cycle_data_error(data):
    try:
        cycle = cycle_from_csv(data, name="fuzz.csv")
    except CycleDataError as exc:
        assert "fuzz.csv" in str(exc)
    else:
        _assert_valid_cycle(cycle)


_cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-1000, 1000).map(str),
    st.sampled_from(["", "abc", "1,5", "nan", "inf", "-0", "1e400", "0x10", " 3 ", "1_0"]),
)


@FAST
@given(
    header=st.sampled_from(["time_s,speed_mph", "time,speed (km/h)", "t,v_mps", "time_s;speed_kmh", "foo,bar"]),
    rows=st.lists(st.tuples(_cell, _cell), max_size=40),
)
def test_any_table_loads_or_raises_cycle_data_error(header, rows):
    sep = ";" if ";" in header else ","
    text = header + "\n" + "\n".join(f"{a}{sep}{b}" for a, b in rows)
    try:
        cycle = cycle_from_csv(text, name="table.csv")
    except CycleDataError as exc:
        assert str(exc).startswith("table.csv:")
    else:
        _assert_valid_cycle(cycle)


@FAST
@given(
    speeds=st.lists(st.floats(0.0, 40.0), min_size=2, max_size=300),
    mass=st.floats(600.0, 4000.0),
    a=st.floats(0.0, 100.0),
    b=st.floats(-0.5, 1.0),
    c=st.floats(0.0, 0.05),
    me=st.floats(0.6, 1.0),
    off=st.floats(0.0, 2000.0),
    acc=st.floats(0.0, 3000.0),
    rf=st.floats(0.0, 1.0),
    grade=st.floats(-10.0, 10.0),
)
def test_random_valid_inputs_give_finite_results(speeds, mass, a, b, c, me, off, acc, rf, grade):
    # Keep accelerations plausible (≤ 10 m/s²) by limiting each step's change.
    v = np.clip(np.cumsum(np.clip(np.diff(np.r_[0.0, speeds]), -9.0, 9.0)), 0.0, None)
    text = "time_s,speed_mps\n" + "\n".join(f"{i},{x:.4f}" for i, x in enumerate(v))
    cycle = cycle_from_csv(text, name="random.csv")
    vehicle = custom_vehicle(
        name="random",
        test_mass_kg=mass,
        a_lbf=a,
        b_lbf_per_mph=b,
        c_lbf_per_mph2=c,
        charge_efficiency=0.88,
        city_mpge=150,
        highway_mpge=130,
    )
    params = PowertrainParams(marginal_efficiency=me, offset_w=off, accessory_w=acc, regen_fraction=rf)
    result = simulate(vehicle, cycle, params, grade_pct=grade)
    summary = result.to_dict()
    flat = [summary["duration_s"], summary["battery_kw_cycle_avg"], summary["tractive_kw_cycle_avg"], summary["beta"]]
    flat += list(summary["battery_wh_per_mi"].values()) if cycle.distance_m > 0 else []
    assert all(math.isfinite(x) for x in flat)
    assert np.all(np.isfinite(result.traces["p_battery_w"]))


# ---- the nasty files, one by one ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        (b"", r"empty"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", r"binary"),
        (b"time_s,speed_mph\n0,0\n", r"at least 2 samples"),
        (b"time_s,speed_mph\n0,0\n1,5\n1,6\n", r"strictly increase"),
        (b"time_s,speed_mph\n0,zero\n1,5\n", r"'zero' is not a number"),
        (b"time_s,speed_mph\n0,nan\n1,5\n", r"finite"),
        (b"time_s,speed\n0,0\n1,5\n", r"unit"),
        (b"time_s,speed_mph\n0,0\n1,-3\n", r"negative"),
    ],
)
def test_nasty_cycle_files(data, pattern):
    with pytest.raises(CycleDataError, match=pattern):
        cycle_from_csv(data, name="nasty.csv")


def test_million_rows_are_refused_with_the_limit():
    data = "time_s,speed_mph\n" + "0,0\n" * 1_000_000
    with pytest.raises(CycleDataError, match=rf"more than the {MAX_SAMPLES} samples"):
        cycle_from_csv(data, name="huge.csv")


def test_excel_style_file_with_bom_and_decimal_commas_loads():
    data = "\ufefftime_s;speed_kmh\r\n0;0\r\n1;3,6\r\n2;7,2\r\n".encode()
    cycle = cycle_from_csv(data, name="excel.csv")
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 1.0, 2.0], atol=1e-12)
    assert any("decimal comma" in note for note in cycle.notes)


# ---- parameter JSON files ------------------------------------------------------------------------------------------


BASE = load_vehicle("bmw-i3-2017").preset


def test_params_json_round_trip():
    text = export.params_json(BASE, "bmw-i3-2017")
    params, notes = export.params_from_json(text.encode(), BASE)
    assert params == BASE
    assert any("bmw-i3-2017" in n for n in notes)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("not json", r"not valid JSON"),
        ("[1, 2]", r"JSON object"),
        ('{"marginal_efficiency": 92}', r"out of range.*fractions, not percent"),
        ('{"offset_w": "abc"}', r"finite number"),
        ('{"max_regen_kw": -5}', r"positive"),
        ('{"accessory_w": true}', r"finite number"),
    ],
)
def test_bad_params_json(text, pattern):
    with pytest.raises(ParameterError, match=pattern):
        export.params_from_json(text.encode(), BASE)


def test_params_json_with_extra_and_missing_keys_keeps_current_values():
    params, notes = export.params_from_json(json.dumps({"offset_w": 200, "colour": "red"}).encode(), BASE)
    assert params.offset_w == 200 and params.marginal_efficiency == BASE.marginal_efficiency
    assert any("ignored unknown keys: colour" in n for n in notes)
    assert any("kept current values" in n for n in notes)


def test_oversized_params_json_is_refused():
    with pytest.raises(ParameterError, match="at most"):
        export.params_from_json(b"{" + b" " * 50_000 + b"}", BASE)


@FAST
@given(st.dictionaries(st.text(max_size=20), st.one_of(st.none(), st.floats(), st.integers(), st.text(max_size=5))))
def test_any_json_object_gives_params_or_parameter_error(obj):
    try:
        params, _ = export.params_from_json(json.dumps(obj).encode(), BASE)
    except ParameterError:
        return
    assert isinstance(params, PowertrainParams)


# ---- broken assets --------------------------------------------------------------------------------------------------


def test_missing_cycle_asset_names_the_file(tmp_path, monkeypatch):
    monkeypatch.setattr(cycles_mod, "CYCLES_DIR", tmp_path)
    cycles_mod.load_cycle.cache_clear()
    try:
        with pytest.raises(AssetError, match=r"udds\.csv"):
            cycles_mod.load_cycle("udds")
    finally:
        cycles_mod.load_cycle.cache_clear()


def test_corrupt_cycle_asset_names_the_file(tmp_path, monkeypatch):
    (tmp_path / "hwfet.csv").write_text("time_s,speed_mph\n0,0\n1,oops\n")
    monkeypatch.setattr(cycles_mod, "CYCLES_DIR", tmp_path)
    cycles_mod.load_cycle.cache_clear()
    try:
        with pytest.raises(AssetError, match=r"hwfet\.csv.*corrupt"):
            cycles_mod.load_cycle("hwfet")
    finally:
        cycles_mod.load_cycle.cache_clear()


def test_corrupt_vehicle_asset_names_the_file(tmp_path, monkeypatch):
    bad = tmp_path / "thesis_vehicles.csv"
    original = vehicles_mod.THESIS_VEHICLES_FILE.read_text().splitlines()
    bad.write_text("\n".join([original[0], original[1].replace("3250", "heavy", 1)]) + "\n")
    monkeypatch.setattr(vehicles_mod, "THESIS_VEHICLES_FILE", bad)
    vehicles_mod._thesis_vehicles.cache_clear()
    try:
        with pytest.raises(AssetError, match=r"thesis_vehicles\.csv.*corrupt"):
            vehicles_mod.load_vehicle("bmw-i3-2017")
    finally:
        vehicles_mod._thesis_vehicles.cache_clear()


def test_a_corrupt_asset_stops_the_dashboard_with_a_message_naming_the_file(tmp_path, monkeypatch):
    from streamlit.testing.v1 import AppTest

    (tmp_path / "hwfet.csv").write_text("time_s,speed_mph\n0,0\n1,oops\n")
    for name in cycles_mod.BUILT_IN_CYCLES.values():
        if name.file != "hwfet.csv" and not (tmp_path / name.file).exists():
            (tmp_path / name.file).write_bytes((cycles_mod.CYCLES_DIR / name.file).read_bytes())
    monkeypatch.setattr(cycles_mod, "CYCLES_DIR", tmp_path)
    cycles_mod.load_cycle.cache_clear()
    try:
        at = AppTest.from_file(
            str(Path(__file__).resolve().parents[1] / "pages" / "2_Tune.py"), default_timeout=60
        ).run()
    finally:
        cycles_mod.load_cycle.cache_clear()
    assert not at.exception
    [error] = [e.value for e in at.error]
    assert "hwfet.csv" in error and "corrupt" in error and "cannot start" in error
