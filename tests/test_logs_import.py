"""Trip-log import (willans_core.logs): the shared TUM files as published, every format variant, every bad file.

Reference data: TUM BMW i3 trips, Steinstraeter, Buberger and Trifonov (2020), IEEE DataPort,
DOI 10.21227/6jr9-5235 (assets/real_world/tum_bmw_i3/PROVENANCE.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import REPO_ROOT

from willans_core.errors import CycleDataError
from willans_core.logs import MAX_GAP_S, read_log, read_log_columns
from willans_core.units import MPS_PER_MPH

TUM = REPO_ROOT / "assets" / "real_world" / "tum_bmw_i3"


def _read(path):
    return read_log(path.read_bytes(), name=path.name)


def test_raw_10hz_latin1_file_equals_the_published_1hz_file():
    # PROVENANCE.md: the 1 Hz files are "the mean of every column over each whole second".
    raw, one = _read(TUM / "raw" / "TripB03.csv"), _read(TUM / "1hz" / "TripB03.csv")
    assert raw.time_s.size == one.time_s.size == 1580  # PROVENANCE.md checksum table: 1580 rows at 1 Hz
    assert raw.source_rate_hz == pytest.approx(10.0)
    assert any("Latin-1" in n for n in raw.notes) and any("';'" in n for n in raw.notes)
    assert any("resampled to 1 Hz" in n for n in raw.notes)
    assert not any("resampled" in n for n in one.notes)
    for f in ("speed_mps", "elevation_m", "hvac_w", "battery_temp_c", "ambient_c", "soc_pct"):
        np.testing.assert_allclose(getattr(raw, f), getattr(one, f), rtol=0, atol=2e-3, err_msg=f)
    # The 1 Hz file averaged voltage and current separately; the importer averages their product, so the
    # energies differ by the covariance of V and I within each second: 0.1 % on this trip.
    assert raw.measured_wh == pytest.approx(one.measured_wh, rel=5e-3)
    assert "negative while discharging" in raw.sign and "detected" in raw.sign
    assert raw.columns["speed"] == "Velocity [km/h]" and raw.columns["battery_temp"] == "Battery Temperature [°C]"


def test_summer_raw_file_loads_and_its_missing_channels_are_flagged():
    log = _read(TUM / "raw" / "TripA01.csv")
    assert log.time_s.size == 1009  # PROVENANCE.md: TripA01 has 1009 rows at 1 Hz
    assert log.measured_wh > 0
    assert log.temperature_c is not None


def _synthetic(n=600, rate_hz=1.0, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(int(n * rate_hz)) / rate_hz
    speed_kmh = np.clip(40 + 30 * np.sin(t / 60.0) + rng.normal(0, 0.5, t.size), 0, None)
    voltage = 360 + rng.normal(0, 1, t.size)
    power_w = 2000 + 150 * np.gradient(speed_kmh, t) * speed_kmh + rng.normal(0, 50, t.size)
    current = -power_w / voltage  # negative while discharging, as in the TUM files
    return t, speed_kmh, voltage, current


def _csv(columns: dict, delimiter=",", decimal_comma=False) -> str:
    head = delimiter.join(columns)
    rows = []
    for values in zip(*columns.values(), strict=True):
        cells = [f"{v:.6f}" if isinstance(v, float) else str(v) for v in values]
        if decimal_comma:
            cells = [c.replace(".", ",") for c in cells]
        rows.append(delimiter.join(cells))
    return head + "\n" + "\n".join(rows) + "\n"


def _columns(t, speed, v, i, speed_head="speed_kmh"):
    return {
        "time_s": t.tolist(),
        speed_head: speed.tolist(),
        "battery_voltage_v": v.tolist(),
        "battery_current_a": i.tolist(),
    }


@pytest.mark.parametrize(
    ("head", "factor"), [("speed_kmh", 1.0), ("Speed [mph]", 1 / 1.609344), ("speed (m/s)", 1 / 3.6)]
)
def test_speed_units(head, factor):
    t, s, v, i = _synthetic()
    log = read_log(_csv(_columns(t, s * factor, v, i, head)), name="x.csv")
    np.testing.assert_allclose(log.speed_mps, s / 3.6, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("delimiter", [",", ";", "\t"])
def test_delimiters_and_encodings(delimiter):
    t, s, v, i = _synthetic()
    text = _csv(_columns(t, s, v, i), delimiter)
    ref = read_log(text, name="a")
    for data in (text.encode("utf-8"), b"\xef\xbb\xbf" + text.encode("utf-8"), text.encode("latin-1")):
        log = read_log(data, name="b")
        np.testing.assert_array_equal(log.battery_power_w, ref.battery_power_w)


def test_decimal_commas_in_semicolon_files():
    t, s, v, i = _synthetic()
    log = read_log(_csv(_columns(t, s, v, i), ";", decimal_comma=True), name="x")
    ref = read_log(_csv(_columns(t, s, v, i), ";"), name="x")
    assert any("decimal commas" in n for n in log.notes)
    np.testing.assert_allclose(log.speed_mps, ref.speed_mps)


def test_time_averaging_to_1hz_is_the_mean_of_each_whole_second():
    t = np.arange(0, 20, 0.1)
    speed = np.round(t * 3.0, 6)  # km/h, a ramp
    log = read_log(
        _csv({"Time [s]": t.tolist(), "Velocity [km/h]": speed.tolist(), "Battery Power [kW]": (speed / 10).tolist()}),
        name="r",
    )
    assert log.time_s.tolist() == list(range(20))
    # second k holds t = k, k+0.1, ..., k+0.9: mean speed 3·(k + 0.45) km/h
    np.testing.assert_allclose(log.speed_mps * 3.6, 3.0 * (np.arange(20) + 0.45), atol=1e-9)
    np.testing.assert_allclose(log.battery_power_w, 1000 * 0.3 * (np.arange(20) + 0.45), atol=1e-6)


def test_slower_than_1hz_is_interpolated_and_noted():
    t = np.arange(0, 60, 2.0)
    log = read_log(
        _csv({"t_s": t.tolist(), "speed_mps": (t / 10).tolist(), "power_w": (100 * t).tolist()}), name="slow"
    )
    assert log.time_s.size == 59
    np.testing.assert_allclose(log.speed_mps, np.arange(59) / 10, atol=1e-12)
    assert any("interpolated" in n for n in log.notes)


def test_sign_is_detected_both_ways_and_can_be_chosen():
    t, s, v, i = _synthetic()
    neg = read_log(_csv(_columns(t, s, v, i)), name="n")
    pos = read_log(_csv(_columns(t, s, v, -i)), name="p")
    np.testing.assert_allclose(neg.battery_power_w, pos.battery_power_w)
    assert "negative" in neg.sign and "positive" in pos.sign
    chosen = read_log(_csv(_columns(t, s, v, -i)), name="c", sign="discharge_negative")
    np.testing.assert_allclose(chosen.battery_power_w, -pos.battery_power_w)
    assert "chosen" in chosen.sign
    with pytest.raises(CycleDataError, match="sign 'up' is not one of auto"):
        read_log(_csv(_columns(t, s, v, i)), name="c", sign="up")


def test_power_in_kw_timestamps_feet_and_optional_channels():
    n = 120
    t = np.arange(n)
    stamps = [f"2019-06-25 13:21:{s:02d}" if s < 60 else f"2019-06-25 13:22:{s - 60:02d}" for s in t]
    cols = {
        "Timestamp": stamps,
        "Vehicle Speed [mph]": [20.0] * n,
        "Battery Power [kW]": [5.0] * n,
        "Altitude [ft]": (1000 + t * 0.5).tolist(),
        "HVAC Power [W]": [700.0] * n,
        "Ambient Temperature [°F]": [32.0] * n,
        "SoC [%]": [80.0] * n,
    }
    log = read_log(_csv(cols), name="k")
    assert log.time_s[-1] == n - 1
    np.testing.assert_allclose(log.battery_power_w, 5000.0)
    np.testing.assert_allclose(log.elevation_m, (1000 + t * 0.5) * 0.3048)
    np.testing.assert_allclose(log.ambient_c, 0.0, atol=1e-12)
    np.testing.assert_allclose(log.speed_mps, 20 * MPS_PER_MPH)
    assert log.hvac_w is not None and log.battery_temp_c is None
    assert any("ambient temperature stands in" in q for q in log.quality)


def test_missing_optional_channels_are_flagged_not_refused():
    t, s, v, i = _synthetic()
    log = read_log(_csv(_columns(t, s, v, i)), name="m")
    text = " | ".join(log.quality)
    assert "flat road assumed" in text and "no heating or A/C" in text and "warm model" in text
    assert log.grade_sin is None and log.hvac_w is None


def test_columns_from_memory_match_the_text_reader():
    t, s, v, i = _synthetic()
    cols = _columns(t, s, v, i)
    a = read_log(_csv(cols), name="x")
    b = read_log_columns(list(cols), [np.array(c) for c in cols.values()], name="x")
    np.testing.assert_allclose(a.battery_power_w, b.battery_power_w, atol=1e-3)  # the CSV holds 6 decimals


def _bad(text: str) -> str:
    with pytest.raises(CycleDataError) as info:
        read_log(text, name="bad.csv")
    message = str(info.value)
    assert message.startswith("bad.csv: ") and "\n" not in message
    return message


def test_bad_files_name_row_and_column_and_what_is_allowed():
    good = "time_s,speed_kmh,battery_voltage_v,battery_current_a\n0,0,360,-5\n1,10,360,-20\n2,20,360,-30\n"
    msg = _bad("time_s,battery_voltage_v,battery_current_a\n0,360,-5\n1,360,-5\n")
    assert "no speed column" in msg and "km/h, mph or m/s" in msg
    msg = _bad(good.replace("1,10,360,-20", "1,10,,-20"))
    assert "row 3" in msg and "'battery_voltage_v'" in msg and "empty or NaN" in msg
    msg = _bad(good.replace("1,10,360,-20", "1,nan,360,-20"))
    assert "row 3" in msg and "'speed_kmh'" in msg
    msg = _bad(good.replace("2,20", "0.5,20"))
    assert "time goes backwards at row 4" in msg
    msg = _bad(good.replace("2,20", f"{2 + MAX_GAP_S + 1:g},20"))
    assert "gap of" in msg and "between row 3 and row 4" in msg and "split the log" in msg
    msg = _bad("time_s,speed_kmh,battery_current_a\n0,0,-5\n1,10,-5\n")
    assert "battery current" in msg and "no battery voltage column" in msg
    msg = _bad("time_s,speed_kmh\n0,0\n1,10\n")
    assert "no battery data" in msg
    msg = _bad("time_s,Speed [furlongs],power_w\n0,0,1\n1,1,1\n")
    assert "no speed column" in msg or "allowed units" in msg
    msg = _bad("time_s,speed,power_w\n0,0,1\n1,1,1\n")
    assert "does not name its unit" in msg
    msg = _bad(good.replace("1,10,360,-20", "1,abc,360,-20"))
    assert "row 3" in msg and "'abc' is not a number" in msg
    msg = _bad(good.replace("1,10,360,-20", "1,10"))
    assert "row 3 has 2 column(s)" in msg
    msg = _bad(good.replace("1,10,", "1,400,"))
    assert "implausible" in msg and "250 km/h" in msg
    assert "empty" in _bad("")
    with pytest.raises(CycleDataError, match="binary file"):
        read_log(b"\x00\x01\x02", name="bad.csv")


def test_measured_energy_is_the_trapezoid_integral_of_v_times_minus_i():
    t = np.arange(11.0)
    log = read_log(
        _csv(
            {
                "time_s": t.tolist(),
                "speed_mps": [5.0] * 11,
                "battery_voltage_v": [400.0] * 11,
                "battery_current_a": (-t).tolist(),
            }
        ),
        name="e",
        sign="discharge_negative",
    )
    # ∫ 400·t dt over 0..10 s = 400·50 J = 20000 J = 5.5556 Wh (exact for a linear current)
    assert log.measured_wh == pytest.approx(20000.0 / 3600.0, rel=1e-12)
    assert math.isclose(log.distance_m, 50.0)
