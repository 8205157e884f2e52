"""Tests for willans_core.cycles: built-in drive cycles, their statistics, and the user CSV loader.

Three kinds, as in HOUSE_STYLE.md: published reference values (each with its source
and an explicit tolerance), hand-worked small cases, and invariants.

Sources cited below:

* docs/METHOD.md, the method with the thesis's equation and table numbers (Table 3.1 is in its §9).
* PROVENANCE = assets/cycles/PROVENANCE.md, "Checks (computed from the written CSVs)" and
  "US06 'City' and 'Highway' split (bags)". Its figures are rounded to the digits shown,
  so the tolerance of each is half a unit in its last digit (see :func:`quoted`).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from willans_core import limits
from willans_core.cycles import (
    BUILT_IN_CYCLES,
    MAX_PLAUSIBLE_ACCEL_MPS2,
    MAX_PLAUSIBLE_SPEED_MPS,
    MAX_SAMPLES,
    US06_HIGHWAY_END_S,
    US06_HIGHWAY_START_S,
    Cycle,
    CycleDataError,
    cycle_from_csv,
    cycle_ids,
    load_cycle,
    load_cycle_or_file,
)
from willans_core.errors import UnknownIdError
from willans_core.units import M_PER_MI, MPS_PER_KMH, MPS_PER_MPH

#: Tolerance for exact arithmetic on one-decimal source values (float rounding only).
EXACT = 1e-9


def quoted(value: float, decimals: int):
    """A figure quoted to ``decimals`` places: equal within half a unit in its last digit.

    The 1e-12 absorbs float rounding in values that sit exactly on a half (US06 Highway
    is 6.23575 mi, quoted as 6.2357).
    """
    return pytest.approx(value, abs=0.5 * 10.0**-decimals + 1e-12)


def csv_text(rows, header: str = "time_s,speed_mps", sep: str = ",") -> str:
    """A CSV text with ``header`` and one line per (time, speed) row."""
    return "\n".join([header, *(f"{t!r}{sep}{v!r}" for t, v in rows)]) + "\n"


# --------------------------------------------------------------------------------------
# Published reference values
# --------------------------------------------------------------------------------------


class TestTable31:
    """Drive-cycle figures of the thesis's Table 3.1, as restated in docs/METHOD.md §9."""

    def test_udds(self):
        stats = load_cycle("udds").stats
        # Thesis Table 3.1 (docs/METHOD.md §9): UDDS average 19.5 mph, "19.59 from the trace". The thesis's
        # 19.5 is a truncation; the trace gives 19.592 (PROVENANCE), so test the 2-decimal figure.
        assert stats.average_speed_mph == quoted(19.59, 2)
        # Thesis Table 3.1 (docs/METHOD.md §9): UDDS max 56.7 mph.
        assert stats.max_speed_mph == quoted(56.7, 1)
        # Thesis Table 3.1 (docs/METHOD.md §9): UDDS peak acceleration 1.48 m/s².
        assert stats.peak_accel_mps2 == quoted(1.48, 2)

    def test_hwfet(self):
        stats = load_cycle("hwfet").stats
        # Thesis Table 3.1 (docs/METHOD.md §9): HWFET average 48.3 mph, max 59.9 mph, peak acceleration 1.43 m/s².
        assert stats.average_speed_mph == quoted(48.3, 1)
        assert stats.max_speed_mph == quoted(59.9, 1)
        assert stats.peak_accel_mps2 == quoted(1.43, 2)


# PROVENANCE "Checks" table: rows, duration s, distance mi (4 dp), avg mph (3 dp), max mph (1 dp),
# peak accel m/s² (4 dp), peak decel m/s² (4 dp), idle s (steps with v = 0 at both ends).
PROVENANCE_CHECKS = {
    "udds": (1370, 1369, 7.4504, 19.592, 56.7, 1.4752, -1.4752, 241),
    "hwfet": (766, 765, 10.2567, 48.267, 59.9, 1.4305, -1.4752, 4),
    "us06": (601, 600, 8.0080, 48.048, 80.3, 3.7551, -3.0846, 39),
    "ftp75": (1875, 1874, 11.0414, 21.211, 56.7, 1.4752, -1.4752, 335),
    "sc03": (601, 600, 3.5795, 21.477, 54.8, 2.2799, -2.7269, 110),
    "nycc": (599, 598, 1.1796, 7.102, 27.7, 2.6822, -2.6375, 191),
}


@pytest.mark.parametrize("cycle_id", list(PROVENANCE_CHECKS))
def test_provenance_checks(cycle_id):
    # Source: PROVENANCE, "Checks (computed from the written CSVs)"; tolerances are the quoted digits.
    rows, duration_s, distance_mi, avg_mph, max_mph, accel, decel, idle_s = PROVENANCE_CHECKS[cycle_id]
    cycle = load_cycle(cycle_id)
    stats = cycle.stats
    assert cycle.time_s.size == rows
    assert stats.duration_s == pytest.approx(duration_s, abs=EXACT)
    assert stats.distance_mi == quoted(distance_mi, 4)
    assert stats.average_speed_mph == quoted(avg_mph, 3)
    assert stats.max_speed_mph == quoted(max_mph, 1)
    assert stats.peak_accel_mps2 == quoted(accel, 4)
    assert stats.peak_decel_mps2 == quoted(decel, 4)
    assert stats.idle_s == pytest.approx(idle_s, abs=EXACT)


def test_provenance_wltc3b_in_km():
    # Source: PROVENANCE "Checks", WLTC 3b row: 1801 rows, 1800 s, 23.2663 km, 46.533 km/h average,
    # 131.3 km/h max, peak accel 1.6667 m/s², 226 idle s. The file is in km/h (header speed_kmh).
    cycle = load_cycle("wltc3b")
    stats = cycle.stats
    assert cycle.time_s.size == 1801
    assert stats.duration_s == pytest.approx(1800.0, abs=EXACT)
    assert cycle.distance_m / 1000.0 == quoted(23.2663, 4)
    assert (cycle.distance_m / stats.duration_s) / MPS_PER_KMH == quoted(46.533, 3)
    assert stats.max_speed_mph * MPS_PER_MPH / MPS_PER_KMH == quoted(131.3, 1)
    assert stats.peak_accel_mps2 == quoted(1.6667, 4)
    assert stats.idle_s == pytest.approx(226.0, abs=EXACT)


# PROVENANCE "US06 'City' and 'Highway' split": distance mi (4 dp), duration s, max mph (1 dp).
# US06 City is bags 1 + 3 (max of 70.7 and 51.6 mph); US06 Highway is bag 2 (61.50 mph average).
US06_PARTS = {
    "us06-city": (1.7722, 235, 70.7),
    "us06-highway": (6.2357, 365, 80.3),
}


@pytest.mark.parametrize("cycle_id", list(US06_PARTS))
def test_provenance_us06_parts(cycle_id):
    # Source: PROVENANCE, US06 split table (bags from NREL FASTSim us06_city_1/highway/city_2).
    distance_mi, duration_s, max_mph = US06_PARTS[cycle_id]
    stats = load_cycle(cycle_id).stats
    assert stats.distance_mi == quoted(distance_mi, 4)
    assert stats.duration_s == pytest.approx(duration_s, abs=EXACT)
    assert stats.max_speed_mph == quoted(max_mph, 1)


def test_provenance_us06_highway_average():
    # Source: PROVENANCE, US06 split table: Highway, bag 2, 61.50 mph average.
    assert load_cycle("us06-highway").stats.average_speed_mph == quoted(61.50, 2)


def test_model_us06_part_distances():
    # Source: docs/METHOD.md §1: "the parts' distances, 1.772 mi and 6.236 mi".
    assert load_cycle("us06-city").distance_mi == quoted(1.772, 3)
    assert load_cycle("us06-highway").distance_mi == quoted(6.236, 3)


# --------------------------------------------------------------------------------------
# Invariants of the built-in cycles
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("cycle_id", cycle_ids())
def test_every_built_in_cycle_loads(cycle_id):
    cycle = load_cycle(cycle_id)
    assert isinstance(cycle, Cycle)
    assert cycle.cycle_id == cycle_id
    assert cycle.name and cycle.description
    assert cycle.notes == ()
    assert not cycle.resampled
    n = cycle.time_s.size
    assert n >= 2
    assert cycle.speed_mps.shape == (n,)
    assert cycle.step_mask.shape == (n - 1,)
    assert cycle.step_mask.dtype == bool
    # 1 Hz from t = 0, exactly as shipped (PROVENANCE "Format of every CSV here").
    np.testing.assert_array_equal(cycle.time_s, np.arange(n, dtype=float))
    assert np.all(cycle.speed_mps >= 0.0)
    assert np.all(cycle.speed_mps <= MAX_PLAUSIBLE_SPEED_MPS)
    assert np.all(np.abs(cycle.step_accel_mps2) <= MAX_PLAUSIBLE_ACCEL_MPS2)
    stats = cycle.stats
    assert all(math.isfinite(value) for value in stats.to_dict().values())
    assert stats.duration_s == pytest.approx(stats.idle_s + stats.moving_s, abs=EXACT)
    assert stats.distance_mi * M_PER_MI == pytest.approx(
        stats.average_speed_mph * MPS_PER_MPH * stats.duration_s, rel=1e-12
    )
    assert stats.peak_decel_mps2 <= 0.0 <= stats.peak_accel_mps2


def test_cycle_ids_are_the_built_ins():
    assert cycle_ids() == list(BUILT_IN_CYCLES)
    assert {"udds", "hwfet", "us06", "us06-city", "us06-highway"} <= set(cycle_ids())


@pytest.mark.parametrize("cycle_id", cycle_ids())
def test_description_matches_stats(cycle_id):
    # The listing's "..., 1369 s, 7.45 mi" must agree with the trace to the digits it shows.
    cycle = load_cycle(cycle_id)
    description = cycle.description
    miles = re.search(r"(\d+\.\d+) mi\b", description)
    assert miles, description
    decimals = len(miles.group(1).split(".")[1])
    assert cycle.distance_mi == quoted(float(miles.group(1)), decimals)
    seconds = re.search(r", (\d+) s,", description)
    if seconds:
        assert cycle.duration_s == pytest.approx(float(seconds.group(1)), abs=EXACT)


def test_us06_parts_partition_us06():
    # docs/METHOD.md §1: US06 City = steps ending at t <= 130 s or t > 495 s; US06 Highway = the rest.
    whole, city, highway = load_cycle("us06"), load_cycle("us06-city"), load_cycle("us06-highway")
    # Same run of the whole cycle: identical samples, complementary step masks.
    np.testing.assert_array_equal(city.speed_mps, whole.speed_mps)
    np.testing.assert_array_equal(highway.speed_mps, whole.speed_mps)
    assert whole.step_mask.all()
    assert not np.any(city.step_mask & highway.step_mask)
    assert np.all(city.step_mask | highway.step_mask)
    end_t = whole.time_s[1:]
    np.testing.assert_array_equal(highway.step_mask, (end_t > US06_HIGHWAY_START_S) & (end_t <= US06_HIGHWAY_END_S))
    # Additive quantities sum to the whole.
    assert city.distance_m + highway.distance_m == pytest.approx(whole.distance_m, rel=1e-12)
    assert city.duration_s + highway.duration_s == pytest.approx(whole.duration_s, abs=EXACT)
    assert city.idle_s + highway.idle_s == pytest.approx(whole.idle_s, abs=EXACT)
    assert city.stats.moving_s + highway.stats.moving_s == pytest.approx(whole.stats.moving_s, abs=EXACT)
    # Extremes of the parts bound the whole.
    assert max(city.stats.max_speed_mph, highway.stats.max_speed_mph) == pytest.approx(
        whole.stats.max_speed_mph, abs=EXACT
    )
    assert max(city.stats.peak_accel_mps2, highway.stats.peak_accel_mps2) == pytest.approx(
        whole.stats.peak_accel_mps2, abs=EXACT
    )


@pytest.mark.parametrize("start_s", [128.0, 130.0, 134.0])
@pytest.mark.parametrize("end_s", [493.0, 495.0, 499.0])
def test_us06_part_distances_do_not_depend_on_boundary_inside_stops(start_s, end_s):
    # PROVENANCE: US06 speed is 0 for t = 128..135 and t = 493..500, so any boundary in those
    # stops gives the same part distances (FASTSim-Java uses 132/494, FASTSim 130/495).
    whole = load_cycle("us06")
    end_t = whole.time_s[1:]
    step_m = whole.step_speed_mps * whole.dt_s
    highway_m = step_m[(end_t > start_s) & (end_t <= end_s)].sum()
    assert highway_m == pytest.approx(load_cycle("us06-highway").distance_m, rel=1e-12)
    assert whole.distance_m - highway_m == pytest.approx(load_cycle("us06-city").distance_m, rel=1e-12)


def test_ftp75_is_udds_plus_repeat_of_first_505_s():
    # PROVENANCE, FTP-75 structural cross-check: ftp75[0..1369] = udds, ftp75[1370..1874] = udds[1..505].
    udds, ftp = load_cycle("udds").speed_mps, load_cycle("ftp75").speed_mps
    np.testing.assert_array_equal(ftp[:1370], udds)
    np.testing.assert_array_equal(ftp[1370:], udds[1:506])


def test_load_cycle_is_cached_and_read_only():
    cycle = load_cycle("udds")
    assert load_cycle("udds") is cycle
    for arr in (cycle.time_s, cycle.speed_mps, cycle.step_mask, cycle.step_speed_mps, cycle.dt_s):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0


def test_step_quantities_hand_worked():
    # Eq. (3.4), (3.5) on a 3-sample trace in m/s: v = 0, 2, 2 -> v_avg = 1, 2; a = 2, 0.
    cycle = cycle_from_csv(csv_text([(0, 0), (1, 2), (2, 2)]))
    np.testing.assert_allclose(cycle.step_speed_mps, [1.0, 2.0], atol=EXACT)
    np.testing.assert_allclose(cycle.step_accel_mps2, [2.0, 0.0], atol=EXACT)
    assert cycle.distance_m == pytest.approx(3.0, abs=EXACT)
    assert cycle.stats.idle_s == pytest.approx(0.0, abs=EXACT)


def test_stops_and_idle_hand_worked():
    # v = 0, 1, 0, 0, 1, 0, 0: steps 1..6 have v_avg = .5, .5, 0, .5, .5, 0 -> 2 idle steps, 2 stops.
    cycle = cycle_from_csv(csv_text([(t, v) for t, v in enumerate([0, 1, 0, 0, 1, 0, 0])]))
    stats = cycle.stats
    assert stats.idle_s == pytest.approx(2.0, abs=EXACT)
    assert stats.moving_s == pytest.approx(4.0, abs=EXACT)
    assert stats.stops == 2
    assert stats.distance_mi * M_PER_MI == pytest.approx(2.0, abs=EXACT)


# --------------------------------------------------------------------------------------
# Ids and paths
# --------------------------------------------------------------------------------------


def test_unknown_cycle_id_names_value_and_choices():
    with pytest.raises(UnknownIdError, match=r"unknown cycle 'la92'; allowed: udds, hwfet"):
        load_cycle("la92")


def test_load_cycle_or_file_prefers_built_in_id():
    assert load_cycle_or_file("hwfet") is load_cycle("hwfet")


def test_load_cycle_or_file_reads_a_csv(tmp_path):
    path = tmp_path / "mine.csv"
    path.write_text("time_s,speed_kmh\n0,0\n1,3.6\n2,7.2\n", encoding="utf-8")
    cycle = load_cycle_or_file(str(path))
    assert cycle.name == "mine.csv"
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 1.0, 2.0], atol=EXACT)


def test_load_cycle_or_file_error_names_the_file(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("time_s,speed\n0,0\n1,1\n", encoding="utf-8")
    with pytest.raises(CycleDataError, match=r"^bad\.csv: .*does not name its unit"):
        load_cycle_or_file(str(path))


@pytest.mark.parametrize("what", ["missing", "directory"])
def test_load_cycle_or_file_neither_id_nor_file(tmp_path, what):
    target = tmp_path / "nothing.csv" if what == "missing" else tmp_path
    with pytest.raises(UnknownIdError, match=r"neither a built-in id \(udds, .*\) nor a readable CSV file"):
        load_cycle_or_file(str(target))


# --------------------------------------------------------------------------------------
# CSV loader: accepted inputs
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("header", "factor_mps"),
    [
        ("time_s,speed_mph", MPS_PER_MPH),
        ("Time (s),Velocity (mph)", MPS_PER_MPH),
        ("t,speed mi/h", MPS_PER_MPH),
        ("time_s,speed_kmh", MPS_PER_KMH),
        ("time,speed (km/h)", MPS_PER_KMH),
        ("seconds,Speed [kph]", MPS_PER_KMH),
        ("time_s,speed_mps", 1.0),
        ("time_s,v (m/s)", 1.0),
        ("time,velocity metres per second", 1.0),
    ],
)
def test_header_units_convert(header, factor_mps):
    cycle = cycle_from_csv(csv_text([(0, 0.0), (1, 10.0), (2, 20.0)], header=header))
    np.testing.assert_allclose(cycle.speed_mps, np.array([0.0, 10.0, 20.0]) * factor_mps, rtol=1e-15)
    assert cycle.notes == ()


def test_kmh_and_ms_give_the_same_cycle():
    # 36 km/h = 10 m/s exactly.
    kmh = cycle_from_csv("time_s,speed_kmh\n0,0\n1,36\n2,36\n")
    mps = cycle_from_csv("time_s,speed_mps\n0,0\n1,10\n2,10\n")
    np.testing.assert_allclose(kmh.speed_mps, mps.speed_mps, rtol=1e-15)
    assert kmh.distance_m == pytest.approx(15.0, rel=1e-15)


def test_columns_found_in_any_order_among_others():
    cycle = cycle_from_csv("grade_pct,speed_mph,time_s\n0,0,0\n0,10,1\n")
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 10 * MPS_PER_MPH], rtol=1e-15)


@pytest.mark.parametrize("as_bytes", [True, False])
def test_bom_prefixed_file(as_bytes):
    text = "\ufefftime_s,speed_mph\n0,0\n1,10\n"
    cycle = cycle_from_csv(text.encode("utf-8") if as_bytes else text)
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 10 * MPS_PER_MPH], rtol=1e-15)


def test_crlf_line_endings():
    cycle = cycle_from_csv(b"time_s,speed_mph\r\n0,0\r\n1,10\r\n")
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 10 * MPS_PER_MPH], rtol=1e-15)


def test_latin1_file_is_read():
    data = "time_s,speed_kmh,Bemerkung\n0,0,Straße\n1,3.6,frei\n".encode("latin-1")
    cycle = cycle_from_csv(data)
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 1.0], atol=EXACT)


@pytest.mark.parametrize("sep", [";", "\t"])
def test_decimal_comma_file_is_accepted_with_a_note(sep):
    data = f"time_s{sep}speed_kmh\n0{sep}0\n1{sep}3,6\n2{sep}7,2\n"
    cycle = cycle_from_csv(data.encode("utf-8"))
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 1.0, 2.0], atol=EXACT)
    assert any("decimal comma" in note for note in cycle.notes)


def test_semicolon_file_with_decimal_points_has_no_note():
    cycle = cycle_from_csv("time_s;speed_kmh\n0;0\n1;3.6\n")
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 1.0], atol=EXACT)
    assert cycle.notes == ()


def test_half_second_steps_are_resampled_to_1_hz_with_a_note():
    # v(t) = 2t m/s at t = 0, 0.5, ..., 3: linear, so interpolation at whole seconds is exact.
    rows = [(t / 2, t * 1.0) for t in range(7)]
    cycle = cycle_from_csv(csv_text(rows))
    np.testing.assert_array_equal(cycle.time_s, [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 2.0, 4.0, 6.0], atol=EXACT)
    assert cycle.resampled
    (note,) = cycle.notes
    assert note.startswith("resampled to 1 Hz")
    assert "0.5" in note and "7 samples became 4" in note


def test_irregular_steps_are_resampled():
    cycle = cycle_from_csv(csv_text([(0, 0.0), (1.5, 3.0), (3, 6.0)]))
    np.testing.assert_array_equal(cycle.time_s, [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 2.0, 4.0, 6.0], atol=EXACT)
    assert cycle.resampled


def test_time_starting_at_5_s_is_shifted_with_a_note():
    cycle = cycle_from_csv(csv_text([(5, 0.0), (6, 1.0), (7, 2.0)]))
    np.testing.assert_array_equal(cycle.time_s, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(cycle.speed_mps, [0.0, 1.0, 2.0], atol=EXACT)
    assert cycle.notes == ("shifted time to start at 0 (file starts at 5 s)",)
    assert not cycle.resampled


def test_shift_and_resample_together():
    cycle = cycle_from_csv(csv_text([(5 + t / 2, t * 1.0) for t in range(5)]))
    np.testing.assert_array_equal(cycle.time_s, [0.0, 1.0, 2.0])
    assert len(cycle.notes) == 2
    assert cycle.notes[0].startswith("shifted time") and cycle.notes[1].startswith("resampled")


def test_bytes_and_str_give_the_same_cycle():
    text = "time_s,speed_mph\n0,0\n1,5.5\n2,7\n"
    a, b = cycle_from_csv(text), cycle_from_csv(text.encode("utf-8"))
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
    np.testing.assert_array_equal(a.time_s, b.time_s)


def test_user_cycle_counts_every_step_and_is_read_only():
    cycle = cycle_from_csv(csv_text([(0, 0), (1, 1), (2, 0)]), name="mine.csv")
    assert cycle.cycle_id == "mine.csv" and cycle.name == "mine.csv"
    assert cycle.step_mask.all() and cycle.step_mask.shape == (2,)
    with pytest.raises(ValueError, match="read-only"):
        cycle.speed_mps[0] = 1.0


def test_limits_are_inclusive():
    # Exactly 250 km/h and exactly 10 m/s² are allowed; the limits reject only values beyond.
    assert cycle_from_csv("time_s,speed_kmh\n0,250\n1,250\n").speed_mps.max() == pytest.approx(
        MAX_PLAUSIBLE_SPEED_MPS, rel=1e-15
    )
    assert cycle_from_csv("time_s,speed_mps\n0,0\n1,10\n").step_accel_mps2[0] == pytest.approx(
        MAX_PLAUSIBLE_ACCEL_MPS2, rel=1e-15
    )


def test_max_samples_rows_are_accepted():
    text = "time_s,speed_mph\n" + "".join(f"{i},0\n" for i in range(MAX_SAMPLES))
    assert cycle_from_csv(text).time_s.size == MAX_SAMPLES


_speeds_mps = st.lists(st.floats(-5.0, 5.0, allow_nan=False), min_size=1, max_size=60).map(
    lambda steps: np.clip(np.cumsum([0.0, *steps]), 0.0, 60.0)
)


@settings(max_examples=40, deadline=None)
@given(speeds=_speeds_mps, unit=st.sampled_from(["mps", "kmh", "mph"]))
def test_round_trip_through_csv(speeds, unit):
    # Any plausible trace written in any unit reads back as the same speeds, with the
    # trapezoid distance of docs/METHOD.md §1.
    factor = {"mps": 1.0, "kmh": MPS_PER_KMH, "mph": MPS_PER_MPH}[unit]
    rows = [(t, float(v) / factor) for t, v in enumerate(speeds)]
    if 0.0 < float(np.sum(0.5 * (speeds[1:] + speeds[:-1]))) < limits.MIN_CYCLE_DISTANCE_M:  # a creep is refused
        with pytest.raises(CycleDataError, match="a cycle that moves must cover at least"):
            cycle_from_csv(csv_text(rows, header=f"time_s,speed_{unit}"))
        return
    cycle = cycle_from_csv(csv_text(rows, header=f"time_s,speed_{unit}"))
    np.testing.assert_allclose(cycle.speed_mps, speeds, rtol=1e-12, atol=1e-12)
    expected_m = float(np.sum(0.5 * (speeds[1:] + speeds[:-1])))
    assert cycle.distance_m == pytest.approx(expected_m, rel=1e-12, abs=1e-9)
    assert cycle.notes == ()


# --------------------------------------------------------------------------------------
# CSV loader: rejected inputs, each message naming the problem
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "match"),
    [
        pytest.param(b"", r"the file is empty; expected a header such as 'time_s,speed_mph'", id="empty"),
        pytest.param(b"\n  \n\n", r"the file is empty", id="blank-lines-only"),
        pytest.param(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", r"binary file, not a CSV text file", id="binary"),
        pytest.param(b"time_s,speed_mph\n", r"0 data row\(s\); a cycle needs at least 2 samples", id="header-only"),
        pytest.param(b"time_s,speed_mph\n0,0\n", r"1 data row\(s\); a cycle needs at least 2 samples", id="single-row"),
        pytest.param(
            b"time_s,speed\n0,0\n1,1\n",
            r"the speed column 'speed' does not name its unit; put mph, km/h or m/s in the header",
            id="header-without-unit",
        ),
        pytest.param(
            b"time_s,grade_pct\n0,0\n1,1\n",
            r"no speed column in header \['time s', 'grade pct'\]; expected .*units: mph, km/h, m/s",
            id="missing-speed-column",
        ),
        pytest.param(b"speed_mph\n0\n1\n", r"no time column in header \['speed mph'\]", id="missing-time-column"),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1,fast\n", r"line 3: speed 'fast' is not a number", id="non-numeric-speed"
        ),
        pytest.param(b"time_s,speed_mph\n0,0\none,1\n", r"line 3: time 'one' is not a number", id="non-numeric-time"),
        pytest.param(b"time_s,speed_mph\n0,0\n1,\n", r"line 3: speed '' is not a number", id="empty-cell"),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1,NaN\n", r"line 3: speed is 'NaN'; every value must be a finite number", id="nan"
        ),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1,inf\n", r"line 3: speed is 'inf'; every value must be a finite number", id="inf"
        ),
        pytest.param(b"time_s,speed_mph\n0,0\ninf,1\n", r"line 3: time is 'inf'", id="inf-time"),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1,-2.5\n",
            r"line 3: speed -2.5 mph is negative; speeds must be >= 0",
            id="negative",
        ),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1,1\n1,2\n",
            r"time must strictly increase, but line 4 has t = 1 s after t = 1 s \(duplicated or out-of-order",
            id="duplicated-time",
        ),
        pytest.param(
            b"time_s,speed_mph\n0,0\n2,1\n1,2\n",
            r"time must strictly increase, but line 4 has t = 1 s after t = 2 s",
            id="decreasing-time",
        ),
        pytest.param(
            b"time_s,speed_kmh\n0,0\n1,250.1\n",
            r"line 3: speed 250.1 km/h is implausible; the limit is 250 km/h",
            id="over-250-kmh",
        ),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1,156\n",
            r"line 3: speed 156 mph is implausible; the limit is 250 km/h \(155.3 mph\)\. Check the unit",
            id="over-250-kmh-in-mph",
        ),
        pytest.param(
            b"time_s,speed_mps\n0,0\n1,10.5\n",
            r"lines 2-3: acceleration 10.5 m/s² is implausible; the limit is ±10 m/s²",
            id="accel-over-10",
        ),
        pytest.param(
            b"time_s,speed_mps\n0,30\n1,19\n", r"lines 2-3: acceleration -11 m/s² is implausible", id="decel-over-10"
        ),
        pytest.param(
            # 0 -> 6 m/s in half a second is 12 m/s²: checked on the file's own steps, before resampling.
            b"time_s,speed_mps\n0,0\n0.5,6\n1,6\n",
            r"acceleration 12 m/s² is implausible",
            id="accel-over-10-in-half-second",
        ),
        pytest.param(
            b"time_s,speed_mph\n0,0\n1\n", r"line 3 has 1 column\(s\); expected a value in column 1", id="short-row"
        ),
        pytest.param(
            b"time_s,speed_mps\n0,0\n0.5,1\n", r"the cycle lasts 0.5 s; at least 1 s is needed", id="shorter-than-1-s"
        ),
    ],
)
def test_bad_input_is_rejected_with_a_message_naming_the_problem(data, match):
    with pytest.raises(CycleDataError, match=match):
        cycle_from_csv(data, name="upload.csv")


def test_error_message_starts_with_the_file_name():
    with pytest.raises(CycleDataError, match=r"^trip 7\.csv: line 3: speed 'x' is not a number$"):
        cycle_from_csv("time_s,speed_mph\n0,0\n1,x\n", name="trip 7.csv")


def test_cycle_data_error_is_a_value_error():
    with pytest.raises(ValueError):
        cycle_from_csv(b"")


def test_more_than_max_samples_rows_are_rejected():
    text = "time_s,speed_mph\n" + "".join(f"{i},0\n" for i in range(MAX_SAMPLES + 1))
    with pytest.raises(CycleDataError, match=rf"{MAX_SAMPLES + 1} rows is more than the {MAX_SAMPLES} samples allowed"):
        cycle_from_csv(text)


# --------------------------------------------------------------------------------------
# Regression tests for loader bugs found in review (fixed)
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("last_t", ["1000000", "1e308"])
def test_resampling_may_not_exceed_max_samples(last_t):
    with pytest.raises(CycleDataError, match=rf"more than the {MAX_SAMPLES} samples allowed"):
        cycle_from_csv(f"time_s,speed_mph\n0,0\n{last_t},0\n")


def test_decimal_comma_after_row_50_is_read():
    rows = "".join(f"{t};0\n" for t in range(60)) + "60;1,8\n61;3,6\n"
    cycle = cycle_from_csv("time_s;speed_kmh\n" + rows)
    np.testing.assert_allclose(cycle.speed_mps[-2:], [0.5, 1.0], atol=EXACT)
    assert any("decimal comma" in note for note in cycle.notes)


def test_line_numbers_count_blank_lines():
    # 'abc' is on line 4 of the file (line 2 is blank).
    with pytest.raises(CycleDataError, match=r"line 4: speed 'abc' is not a number"):
        cycle_from_csv("time_s,speed_mph\n\n0,0\n1,abc\n")


@pytest.mark.parametrize("header", ["time_ms,speed_kmh", "time_min,speed_kmh", "time (h),speed_kmh"])
def test_time_in_other_units_is_rejected(header):
    with pytest.raises(CycleDataError, match=r"time"):
        cycle_from_csv(f"{header}\n0,0\n1,1\n2,2\n")


def test_underscore_in_number_is_rejected():
    with pytest.raises(CycleDataError, match=r"line 3: speed '1_0' is not a number"):
        cycle_from_csv("time_s,speed_mph\n0,0\n1,1_0\n")
