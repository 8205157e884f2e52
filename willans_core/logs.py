"""Logged drives: read a trip log (CSV, TSV or ``;``-separated) into 1 Hz arrays.

A log is a table with one row per sample. Columns are found by name and unit
(``Velocity [km/h]``, ``speed_mph``, ``Battery Voltage (V)``...), see
:data:`CHANNELS`. Every sample rate is accepted: the log is resampled to 1 Hz
by **time-averaging**: sample ``k`` of the result is the mean of every sample
whose time ``t - t0`` falls in the whole second ``[k, k+1)``. A log at 1 Hz
comes out unchanged; a log slower than 1 Hz leaves seconds without a sample,
which are filled by linear interpolation between their neighbours (and
``TripLog.notes`` says how many). Gaps longer than :data:`MAX_GAP_S` are
refused: split the log into trips there.

Battery power is positive while discharging. It comes from a power column
(W or kW) or from voltage × current; the sign convention is detected from the
data (battery power must rise when the car accelerates) unless the caller
chooses it, and ``TripLog.sign`` says which it was and how it was found.

Pure Python and numpy: no pandas. Errors are :class:`~willans_core.errors.CycleDataError`
with the file, row and column and what is allowed.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from functools import cached_property

import numpy as np

from .cycles import MAX_PLAUSIBLE_SPEED_MPS, Cycle
from .errors import CycleDataError
from .roadload import elevation_grade_sin
from .units import J_PER_WH, MPS_PER_KMH, MPS_PER_MPH

#: Longest time between two samples that the importer bridges [s]; a longer gap is an error.
MAX_GAP_S = 5.0
#: Most data rows a log may have (about 14 h at 10 Hz).
MAX_ROWS = 500_000
#: Most seconds a log may last after resampling (about 28 h).
MAX_SECONDS = 100_000
#: Shortest distance a trip must cover to be predicted or fitted [m].
MIN_DISTANCE_M = 100.0
#: Heating power above this [W] at an ambient temperature of at least
#: :data:`WARM_AMBIENT_C` counts as implausible (nobody heats a cabin at 20 °C).
HEATING_IMPLAUSIBLE_W = 300.0
#: Ambient temperature above which heating is implausible [°C].
WARM_AMBIENT_C = 20.0
#: Share of a trip's seconds with implausible heating that flags the trip.
HEATING_IMPLAUSIBLE_SHARE = 0.10

SIGN_CHOICES = ("auto", "discharge_positive", "discharge_negative")

_POWER_UNITS = {"w": 1.0, "kw": 1000.0}
_TEMP_UNITS = {"°c": "c", "degc": "c", "c": "c", "deg c": "c", "°f": "f", "degf": "f", "f": "f", "deg f": "f", "k": "k"}


@dataclass(frozen=True)
class Channel:
    """A quantity a log may hold: the header names it goes by and its units (factor to SI)."""

    key: str
    label: str
    names: tuple[str, ...]
    units: dict
    required: bool = False


#: The channels the importer looks for, in order; names are matched after lower-casing, with
#: ``_`` read as a space and the unit (``[km/h]``, ``(km/h)`` or a trailing ``_kmh``) taken off.
CHANNELS: tuple[Channel, ...] = (
    Channel(
        "time",
        "time",
        ("time", "t", "timestamp", "time stamp", "datetime", "date time", "elapsed time"),
        {"s": 1.0, "sec": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0, "": 1.0},
    ),
    Channel(
        "speed",
        "speed",
        ("velocity", "speed", "vehicle speed", "vehicle velocity", "gps speed", "wheel speed"),
        {"km/h": MPS_PER_KMH, "kmh": MPS_PER_KMH, "kph": MPS_PER_KMH, "mph": MPS_PER_MPH, "m/s": 1.0, "mps": 1.0},
        required=True,
    ),
    Channel(
        "voltage",
        "battery voltage",
        ("battery voltage", "pack voltage", "hv battery voltage", "hv voltage", "voltage"),
        {"v": 1.0},
    ),
    Channel(
        "current",
        "battery current",
        ("battery current", "pack current", "hv battery current", "hv current", "current"),
        {"a": 1.0},
    ),
    Channel(
        "power", "battery power", ("battery power", "pack power", "hv battery power", "hv power", "power"), _POWER_UNITS
    ),
    Channel("elevation", "elevation", ("elevation", "altitude", "height", "gps altitude"), {"m": 1.0, "ft": 0.3048}),
    Channel("grade", "grade", ("grade", "road grade", "slope", "gradient", "incline"), {"%": 1.0, "pct": 1.0}),
    Channel(
        "heating",
        "heating power",
        ("heating power can", "heating power", "heater power", "cabin heater power", "ptc power"),
        _POWER_UNITS,
    ),
    Channel(
        "ac",
        "A/C power",
        ("aircon power", "air con power", "a/c power", "ac power", "air conditioning power", "compressor power"),
        _POWER_UNITS,
    ),
    Channel("hvac", "HVAC power", ("hvac power", "climate power", "climate control power"), _POWER_UNITS),
    Channel(
        "ambient",
        "ambient temperature",
        (
            "ambient temperature",
            "outside temperature",
            "outdoor temperature",
            "ambient temp",
            "outside air temperature",
        ),
        _TEMP_UNITS,
    ),
    Channel(
        "battery_temp",
        "battery temperature",
        ("battery temperature", "battery temp", "pack temperature", "cell temperature"),
        _TEMP_UNITS,
    ),
    Channel("soc", "state of charge", ("soc", "state of charge", "battery soc"), {"%": 1.0, "pct": 1.0}),
)
_BY_KEY = {c.key: c for c in CHANNELS}
_UNIT_BRACKET = re.compile(r"^(?P<name>.*?)\s*[\[(]\s*(?P<unit>[^\])]*?)\s*[\])]?\s*$")
_UNIT_SUFFIX = re.compile(r"^(?P<name>.*?)[\s_]+(?P<unit>km/h|kmh|kph|mph|m/s|mps|kw|w|v|a|degc|degf|pct|ms|s|m|ft)$")


@dataclass(frozen=True, kw_only=True, eq=False)
class TripLog:
    """One logged trip at 1 Hz.

    Every array has one value per second, shape (N+1,), ``time_s = 0..N``.
    Optional channels are ``None`` when the log does not hold them.

    Parameters
    ----------
    name : str
        The file's name.
    time_s, speed_mps, battery_power_w : ndarray
        Seconds from the start; speed [m/s]; battery power [W], positive while discharging.
    elevation_m, grade_pct : ndarray or None
        Elevation [m] or road grade [%] as logged.
    heating_w, ac_w, hvac_w : ndarray or None
        Heating, air-conditioning and total HVAC power [W]; ``hvac_w`` is the
        logged total or heating + A/C.
    ambient_c, battery_temp_c, soc_pct : ndarray or None
        Temperatures [°C] and state of charge [%].
    source_rate_hz : float
        Median sample rate of the file.
    sign : str
        How battery power was signed, in words, and whether detected or chosen.
    columns : dict
        Channel key → the header it was read from.
    notes : tuple of str
        What was done to the input (encoding, delimiter, resampling, units).
    quality : tuple of str
        Data-quality findings: what is missing or implausible (empty when none).
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    battery_power_w: np.ndarray
    elevation_m: np.ndarray | None = None
    grade_pct: np.ndarray | None = None
    heating_w: np.ndarray | None = None
    ac_w: np.ndarray | None = None
    hvac_w: np.ndarray | None = None
    ambient_c: np.ndarray | None = None
    battery_temp_c: np.ndarray | None = None
    soc_pct: np.ndarray | None = None
    source_rate_hz: float = 1.0
    sign: str = ""
    columns: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    quality: tuple[str, ...] = ()

    def __post_init__(self):
        for f in (
            "time_s",
            "speed_mps",
            "battery_power_w",
            "elevation_m",
            "grade_pct",
            "heating_w",
            "ac_w",
            "hvac_w",
            "ambient_c",
            "battery_temp_c",
            "soc_pct",
        ):
            value = getattr(self, f)
            if value is not None:
                arr = np.array(value, dtype=float)
                arr.setflags(write=False)
                object.__setattr__(self, f, arr)

    @property
    def duration_s(self) -> float:
        """Trip duration [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    @cached_property
    def distance_m(self) -> float:
        """Distance [m]: the trapezoid sum of speed."""
        return float(np.sum(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1]) * np.diff(self.time_s)))

    @property
    def measured_wh(self) -> float:
        """Measured battery energy ``∫ P_bat dt`` [Wh] (trapezoid), positive for a net discharge."""
        return float(np.sum(step_mean(self.battery_power_w) * np.diff(self.time_s))) / J_PER_WH

    @property
    def temperature_c(self) -> np.ndarray | None:
        """The temperature the cold model uses: battery temperature, else ambient, else None."""
        return self.battery_temp_c if self.battery_temp_c is not None else self.ambient_c

    @cached_property
    def grade_sin(self) -> np.ndarray | None:
        """Road grade per step as ``sin θ``: from elevation (smoothed over distance), or the logged grade."""
        if self.elevation_m is not None:
            return elevation_grade_sin(self.time_s, self.speed_mps, self.elevation_m)
        if self.grade_pct is not None:
            return np.sin(np.arctan(step_mean(self.grade_pct) / 100.0))
        return None

    @cached_property
    def cycle(self) -> Cycle:
        """The trip as a drive cycle, with its grade: what the energy engine runs on."""
        return Cycle(
            cycle_id=self.name,
            name=self.name,
            time_s=self.time_s,
            speed_mps=self.speed_mps,
            step_mask=np.ones(self.time_s.size - 1, dtype=bool),
            description=f"logged trip {self.name}",
            notes=self.notes,
            grade_sin=self.grade_sin,
        )


def step_mean(values: np.ndarray) -> np.ndarray:
    """Per-step value of a 1 Hz channel: the mean of the samples at either end, shape (N,)."""
    return 0.5 * (values[1:] + values[:-1])


def read_log(data: bytes | str, *, name: str = "uploaded log", sign: str = "auto") -> TripLog:
    """Read one trip log into a :class:`TripLog` at 1 Hz.

    Parameters
    ----------
    data : bytes or str
        The file's content: CSV, TSV or ``;``-separated, UTF-8 or Latin-1, one
        header row naming each column and its unit.
    name : str
        The file's name, for messages and plots.
    sign : {"auto", "discharge_positive", "discharge_negative"}
        Sign of the logged current (or power) while the battery discharges;
        ``"auto"`` detects it from the data.

    Returns
    -------
    TripLog

    Raises
    ------
    CycleDataError
        Naming the file, the row and the column, and what is allowed: no speed
        column, no battery data, a current without a voltage, an empty or
        non-numeric cell, time going backwards, a gap, an implausible speed.
    """
    if sign not in SIGN_CHOICES:
        raise CycleDataError(f"{name}: sign {sign!r} is not one of {', '.join(SIGN_CHOICES)}")
    text, notes = _decode(data, name)
    lines = text.splitlines()
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise CycleDataError(f"{name}: the file is empty; expected a header row such as 'time_s,speed_kmh,...'")
    delimiter = _delimiter(lines[first])
    notes.append({";": "';'-separated", "\t": "tab-separated", ",": "comma-separated"}[delimiter])
    header_raw = next(csv.reader([lines[first]], delimiter=delimiter))
    found = _find_columns(header_raw, name)
    body = lines[first + 1 :]
    if any(not line or line.isspace() for line in body):
        numbered = [(i + 1, line) for i, line in enumerate(lines) if i > first and line.strip()]
        body, body_nos = [line for _, line in numbered], [no for no, _ in numbered]
    else:
        body_nos = list(range(first + 2, first + 2 + len(body)))
    if len(body) > MAX_ROWS:
        raise CycleDataError(f"{name}: {len(body)} data rows is more than the {MAX_ROWS} allowed (about 14 h at 10 Hz)")
    if len(body) < 2:
        raise CycleDataError(f"{name}: {len(body)} data row(s); a trip needs at least 2 samples")
    decimal_comma = delimiter != "," and _has_decimal_comma(body[:50], delimiter)
    if decimal_comma:
        notes.append("read decimal commas as decimal points")
    raw, row_nos = _read_columns(body, body_nos, delimiter, found, header_raw, name, decimal_comma)
    return _build(raw, row_nos, found, header_raw, name, sign, notes)


def read_log_columns(header: Sequence[str], columns: Sequence[np.ndarray], *, name: str, sign: str = "auto") -> TripLog:
    """Build a :class:`TripLog` from columns already in memory (a Parquet file, a data frame's columns).

    ``header`` names each column as a log file's header would (``Velocity [km/h]``);
    ``columns`` holds numbers (or, for time, numbers or ISO 8601 strings or datetimes).
    Same rules and messages as :func:`read_log`, with rows counted from 2.
    """
    if sign not in SIGN_CHOICES:
        raise CycleDataError(f"{name}: sign {sign!r} is not one of {', '.join(SIGN_CHOICES)}")
    header = [str(h) for h in header]
    if len(header) != len(columns):
        raise CycleDataError(f"{name}: {len(header)} column names for {len(columns)} columns")
    found = _find_columns(header, name)
    n = len(columns[0]) if columns else 0
    if n < 2:
        raise CycleDataError(f"{name}: {n} row(s); a trip needs at least 2 samples")
    if n > MAX_ROWS:
        raise CycleDataError(f"{name}: {n} rows is more than the {MAX_ROWS} allowed (about 14 h at 10 Hz)")
    row_nos = list(range(2, n + 2))
    raw: dict[str, np.ndarray] = {}
    for key, (col, _) in found.items():
        values = np.asarray(columns[col])
        if key == "time" and values.dtype.kind in "MO" + "U":
            stamps = values.astype("datetime64[ns]") if values.dtype.kind != "M" else values
            raw[key] = (stamps - stamps[0]).astype("timedelta64[ns]").astype(np.int64) / 1e9
            found[key] = (col, "iso")
            continue
        try:
            arr = values.astype(float)
        except (TypeError, ValueError):
            raise CycleDataError(f"{name}: column {header[col]!r} is not numeric") from None
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size and (_BY_KEY[key].required or key in ("time", "voltage", "current", "power")):
            raise CycleDataError(
                f"{name}: row {row_nos[int(bad[0])]}, column {header[col]!r}: the {_BY_KEY[key].label} is empty "
                "or NaN; every row needs a number there"
            )
        raw[key] = arr
    return _build(raw, row_nos, found, header, name, sign, [])


def _decode(data: bytes | str, name: str) -> tuple[str, list[str]]:
    if isinstance(data, str):
        return data.lstrip("\ufeff"), []
    if b"\x00" in data[:4096]:
        raise CycleDataError(f"{name}: this is a binary file, not a text log (CSV, TSV or ';'-separated)")
    try:
        return data.decode("utf-8-sig"), ["read as UTF-8"]
    except UnicodeDecodeError:
        return data.decode("latin-1"), ["read as Latin-1 (not valid UTF-8)"]


def _delimiter(header: str) -> str:
    counts = {d: header.count(d) for d in (";", "\t", ",")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def _has_decimal_comma(lines: list[str], delimiter: str) -> bool:
    pattern = re.compile(r"^\s*-?\d+,\d+\s*$")
    return any(pattern.match(cell) for line in lines for cell in line.split(delimiter))


def _split_header(cell: str) -> tuple[str, str]:
    """A header cell → (normalised name, normalised unit or '')."""
    text = " ".join(cell.strip().split())
    unit = ""
    m = _UNIT_BRACKET.match(text)
    if m and ("[" in text or "(" in text):
        text, unit = m.group("name"), m.group("unit")
    else:
        m = _UNIT_SUFFIX.match(text.lower())
        if m and m.group("name"):
            text, unit = m.group("name"), m.group("unit")
    name = " ".join(text.lower().replace("_", " ").split()).strip(" .:")
    unit = unit.strip().lower().replace(" ", "")
    unit = {
        "kmh": "km/h",
        "kph": "km/h",
        "mps": "m/s",
        "°c": "°c",
        "ºc": "°c",
        "degc": "°c",
        "c": "°c",
        "°f": "°f",
        "degf": "°f",
        "f": "°f",
        "pct": "%",
        "sec": "s",
        "msec": "ms",
    }.get(unit, unit)
    return name, unit


def _find_columns(header: list[str], name: str) -> dict[str, tuple[int, str]]:
    """Channel key → (column index, unit), by name; raises for what is required and missing."""
    parsed = [_split_header(h) for h in header]
    found: dict[str, tuple[int, str]] = {}
    used: set[int] = set()
    for channel in CHANNELS:
        for wanted in channel.names:
            hit = next((i for i, (n, _) in enumerate(parsed) if n == wanted and i not in used), None)
            if hit is not None:
                found[channel.key] = (hit, parsed[hit][1])
                used.add(hit)
                break
    shown = ", ".join(repr(h.strip()[:40]) for h in header[:12]) + (
        f" and {len(header) - 12} more" if len(header) > 12 else ""
    )
    if "speed" not in found:
        raise CycleDataError(
            f"{name}: no speed column among {shown}; expected one named "
            f"{', '.join(repr(n) for n in _BY_KEY['speed'].names[:3])} with its unit (km/h, mph or m/s), "
            "e.g. 'Velocity [km/h]' or 'speed_mph'"
        )
    if "current" in found and "voltage" not in found and "power" not in found:
        raise CycleDataError(
            f"{name}: column {header[found['current'][0]].strip()!r} holds a battery current but there is no "
            "battery voltage column; give 'Battery Voltage [V]' with the current, or a 'Battery Power [kW]' column"
        )
    if "voltage" in found and "current" not in found and "power" not in found:
        raise CycleDataError(
            f"{name}: column {header[found['voltage'][0]].strip()!r} holds a battery voltage but there is no "
            "battery current column; give 'Battery Current [A]' with the voltage, or a 'Battery Power [kW]' column"
        )
    if "power" not in found and not ("voltage" in found and "current" in found):
        raise CycleDataError(
            f"{name}: no battery data among {shown}; expected 'Battery Voltage [V]' and 'Battery Current [A]', "
            "or 'Battery Power [W]' (or [kW])"
        )
    for key, (col, unit) in found.items():
        channel = _BY_KEY[key]
        if unit not in channel.units and not (key == "time" and unit in ("", "iso")):
            allowed = ", ".join(u for u in channel.units if u) or "none"
            if unit == "":
                raise CycleDataError(
                    f"{name}: column {header[col].strip()!r} ({channel.label}) does not name its unit; "
                    f"put one of {allowed} in the header, e.g. '{channel.names[0].title()} [{next(iter(channel.units))}]'"
                )
            raise CycleDataError(
                f"{name}: column {header[col].strip()!r} ({channel.label}) is in {unit!r}; allowed units: {allowed}"
            )
    return found


def _read_columns(body, body_nos, delimiter, found, header, name, decimal_comma):
    """Parse the found columns into float arrays (NaN for empty optional cells) and file row numbers."""
    cols = {key: col for key, (col, _) in found.items()}
    need = max(cols.values())
    if not decimal_comma:
        fast = _read_fast(body, delimiter, cols)
        if fast is not None:
            return fast, body_nos
    values: dict[str, list[float]] = {key: [] for key in cols}
    row_nos: list[int] = []
    time_text: list[str] = []
    iso_time = False
    reader = csv.reader(body, delimiter=delimiter)
    try:
        for row, line_no in zip(reader, body_nos, strict=True):
            if len(row) <= need:
                raise CycleDataError(
                    f"{name}: row {line_no} has {len(row)} column(s); the header has {len(header)} and "
                    f"column {need + 1} ({header[need].strip()!r}) is needed"
                )
            row_nos.append(line_no)
            for key, col in cols.items():
                cell = row[col].strip()
                if key == "time" and (iso_time or (cell and not _is_number(cell, decimal_comma))):
                    iso_time = True
                    time_text.append(cell)
                    values[key].append(math.nan)
                    continue
                values[key].append(_cell(cell, key, col, line_no, header, name, decimal_comma))
    except csv.Error as exc:
        raise CycleDataError(f"{name}: row {body_nos[min(reader.line_num, len(body_nos)) - 1]}: {exc}") from None
    arrays = {key: np.array(v, dtype=float) for key, v in values.items()}
    if iso_time:
        arrays["time"] = _timestamps(time_text, row_nos, header[cols["time"]], name)
        found["time"] = (found["time"][0], "iso")
    return arrays, row_nos


def _read_fast(body, delimiter, cols) -> dict[str, np.ndarray] | None:
    """Parse a clean file with numpy's C parser.

    Every needed cell must be a finite number; None sends the file to the careful reader, which names
    the first bad cell.
    """
    keys = list(cols)
    order = sorted(range(len(keys)), key=lambda j: cols[keys[j]])
    use = [cols[keys[j]] for j in order]
    try:
        table = np.loadtxt(body, delimiter=delimiter, usecols=use, dtype=float, ndmin=2, quotechar='"')
    except (ValueError, IndexError):
        return None
    if table.shape[0] != len(body) or not np.all(np.isfinite(table)):
        return None
    return {keys[j]: table[:, k].copy() for k, j in enumerate(order)}


def _is_number(cell: str, decimal_comma: bool) -> bool:
    try:
        float(cell.replace(",", ".") if decimal_comma else cell)
    except ValueError:
        return False
    return True


def _cell(cell: str, key: str, col: int, line_no: int, header, name: str, decimal_comma: bool) -> float:
    channel = _BY_KEY[key]
    where = f"{name}: row {line_no}, column {header[col].strip()!r}"
    if cell == "" or cell.lower() in ("nan", "na", "n/a", "null", "none", "-"):
        if channel.required or key in ("time", "voltage", "current", "power"):
            raise CycleDataError(
                f"{where}: the {channel.label} is empty or NaN; every row needs a number there "
                "(optional channels such as temperatures may be empty)"
            )
        return math.nan
    try:
        value = float(cell.replace(",", ".") if decimal_comma else cell)
    except ValueError:
        raise CycleDataError(f"{where}: {cell[:40]!r} is not a number") from None
    if not math.isfinite(value):
        raise CycleDataError(f"{where}: {cell[:40]!r} is not a finite number")
    return value


def _timestamps(texts: list[str], row_nos: list[int], head: str, name: str) -> np.ndarray:
    out = np.empty(len(texts))
    for i, cell in enumerate(texts):
        try:
            stamp = datetime.fromisoformat(cell.replace("Z", "+00:00"))
        except ValueError:
            raise CycleDataError(
                f"{name}: row {row_nos[i]}, column {head.strip()!r}: {cell[:40]!r} is neither seconds nor an "
                "ISO 8601 timestamp such as '2019-06-25 13:21:14.1'"
            ) from None
        out[i] = stamp.timestamp()
    return out


def _build(raw, row_nos, found, header, name, sign, notes) -> TripLog:
    n = len(row_nos)
    if "time" in raw:
        t = raw["time"] * (1.0 if found["time"][1] in ("", "iso") else _BY_KEY["time"].units[found["time"][1]])
        if found["time"][1] == "":
            notes.append(f"time column {header[found['time'][0]].strip()!r} read as seconds")
    else:
        t = np.arange(n, dtype=float)
        notes.append("no time column: one sample per second assumed")
    dt = np.diff(t)
    back = np.flatnonzero(dt < 0)
    if back.size:
        i = int(back[0])
        raise CycleDataError(
            f"{name}: time goes backwards at row {row_nos[i + 1]}: t = {t[i + 1]:g} s after t = {t[i]:g} s "
            f"(row {row_nos[i]}); time must never decrease"
        )
    gap = np.flatnonzero(dt > MAX_GAP_S)
    if gap.size:
        i = int(gap[0])
        raise CycleDataError(
            f"{name}: a gap of {dt[i]:g} s between row {row_nos[i]} and row {row_nos[i + 1]}; at most "
            f"{MAX_GAP_S:g} s between samples is bridged: split the log into trips there"
        )
    rel = t - t[0]
    if rel[-1] + 1 > MAX_SECONDS:
        raise CycleDataError(f"{name}: the log lasts {rel[-1]:g} s; at most {MAX_SECONDS} s (about 28 h) are allowed")
    positive = dt[dt > 0]
    rate = float(1.0 / np.median(positive)) if positive.size else 1.0
    speed = raw["speed"] * _BY_KEY["speed"].units[found["speed"][1]]
    fast = np.flatnonzero(speed > MAX_PLAUSIBLE_SPEED_MPS)
    if fast.size:
        i = int(fast[0])
        raise CycleDataError(
            f"{name}: row {row_nos[i]}, column {header[found['speed'][0]].strip()!r}: speed {raw['speed'][i]:g} "
            f"{found['speed'][1]} is implausible; the limit is 250 km/h. Check the unit in the header"
        )
    neg = np.flatnonzero(speed < 0)
    if neg.size:
        i = int(neg[0])
        raise CycleDataError(
            f"{name}: row {row_nos[i]}, column {header[found['speed'][0]].strip()!r}: speed {raw['speed'][i]:g} "
            "is negative; speeds must be >= 0"
        )
    if "power" in found:
        p_raw = raw["power"] * _POWER_UNITS[found["power"][1]]
        what = "battery power"
    else:
        p_raw = raw["voltage"] * raw["current"]
        what = "battery current"
    channels = {"speed": speed, "power": p_raw}
    for key in ("elevation", "grade", "heating", "ac", "hvac", "soc"):
        if key in raw:
            channels[key] = raw[key] * _BY_KEY[key].units[found[key][1]]
    for key in ("ambient", "battery_temp"):
        if key in raw:
            channels[key] = _to_celsius(raw[key], found[key][1])
    seconds, resample_note = _resample(rel, channels)
    if resample_note:
        notes.append(resample_note)
    speed_1hz = seconds.pop("speed")
    p_1hz = seconds.pop("power")
    flip, sign_text = _sign(p_1hz, speed_1hz, sign, what)
    p_1hz = -p_1hz if flip else p_1hz
    hvac = seconds.get("hvac")
    if hvac is None and ("heating" in seconds or "ac" in seconds):
        hvac = np.nan_to_num(seconds.get("heating", 0.0)) + np.nan_to_num(seconds.get("ac", 0.0))
        hvac = np.broadcast_to(hvac, speed_1hz.shape).copy()
    columns = {key: header[col].strip() for key, (col, _) in found.items()}
    time_1hz = np.arange(speed_1hz.size, dtype=float)
    log = TripLog(
        name=name,
        time_s=time_1hz,
        speed_mps=speed_1hz,
        battery_power_w=p_1hz,
        elevation_m=seconds.get("elevation"),
        grade_pct=seconds.get("grade"),
        heating_w=seconds.get("heating"),
        ac_w=seconds.get("ac"),
        hvac_w=hvac,
        ambient_c=seconds.get("ambient"),
        battery_temp_c=seconds.get("battery_temp"),
        soc_pct=seconds.get("soc"),
        source_rate_hz=rate,
        sign=sign_text,
        columns=columns,
        notes=tuple(notes),
    )
    return _with_quality(log)


def _to_celsius(values: np.ndarray, unit: str) -> np.ndarray:
    kind = _TEMP_UNITS.get(unit, "c")
    if kind == "f":
        return (values - 32.0) * 5.0 / 9.0
    if kind == "k":
        return values - 273.15
    return values


def _resample(rel_t: np.ndarray, channels: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], str]:
    """Time-average every channel over whole seconds; interpolate seconds with no sample; drop all-empty channels."""
    k = np.floor(rel_t + 1e-9).astype(np.int64)
    n = int(k[-1]) + 1
    counts = np.bincount(k, minlength=n)
    out: dict[str, np.ndarray] = {}
    empty_seconds = int(np.sum(counts == 0))
    for key, values in channels.items():
        ok = np.isfinite(values)
        if not ok.any():
            continue
        sums = np.bincount(k[ok], weights=values[ok], minlength=n)
        cnt = np.bincount(k[ok], minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(cnt > 0, sums / np.maximum(cnt, 1), np.nan)
        have = cnt > 0
        if not have.all():
            idx = np.arange(n)
            mean = np.interp(idx, idx[have], mean[have])
        out[key] = mean
    exact = bool(np.all(counts == 1)) and np.allclose(rel_t, np.arange(n), atol=1e-9)
    if exact:
        return out, ""
    note = f"resampled to 1 Hz by averaging each whole second ({rel_t.size} samples became {n} seconds)"
    if empty_seconds:
        note += f"; {empty_seconds} second(s) without a sample were interpolated linearly"
    return out, note


def _sign(p_raw: np.ndarray, speed: np.ndarray, sign: str, what: str) -> tuple[bool, str]:
    """Whether to negate the raw product, and a sentence saying which convention and how it was found."""
    if sign != "auto":
        flip = sign == "discharge_negative"
        word = "negative" if flip else "positive"
        return flip, f"{what} is {word} while discharging (chosen)"
    accel_power = np.diff(speed) * step_mean(speed)  # > 0 while accelerating
    p_step = step_mean(p_raw)
    strong = accel_power > np.percentile(accel_power, 90) if accel_power.size > 10 else accel_power > 0
    score = float(np.sum(p_step[strong])) if strong.any() else float(np.sum(p_raw))
    flip = score < 0
    word = "negative" if flip else "positive"
    return flip, f"{what} is {word} while discharging (detected: battery power must rise when the car accelerates)"


def _with_quality(log: TripLog) -> TripLog:
    flags: list[str] = []
    if log.distance_m < MIN_DISTANCE_M:
        flags.append(f"covers only {log.distance_m:.0f} m; a trip needs at least {MIN_DISTANCE_M:.0f} m to be fitted")
    if log.elevation_m is None and log.grade_pct is None:
        flags.append("no elevation or grade: flat road assumed")
    elif log.elevation_m is not None and log.distance_m > 1000 and float(np.ptp(log.elevation_m)) == 0.0:
        flags.append(
            f"elevation reads {log.elevation_m[0]:g} m throughout {log.distance_m / 1000:.1f} km: no elevation signal"
        )
    if log.hvac_w is None:
        flags.append("no heating or A/C power: their load is in the fitted accessory load")
    if log.temperature_c is None:
        flags.append("no battery or ambient temperature: the warm model is used")
    elif log.battery_temp_c is None:
        flags.append("no battery temperature: ambient temperature stands in for it")
    if log.heating_w is not None and log.ambient_c is not None:
        warm_heat = (log.heating_w > HEATING_IMPLAUSIBLE_W) & (log.ambient_c >= WARM_AMBIENT_C)
        share = float(np.mean(warm_heat))
        if share > HEATING_IMPLAUSIBLE_SHARE:
            flags.append(
                f"heating power implausible: {np.median(log.heating_w[warm_heat]) / 1000:.1f} kW for "
                f"{share:.0%} of the trip at an ambient {np.median(log.ambient_c[warm_heat]):.0f} °C "
                f"(≥ {WARM_AMBIENT_C:g} °C)"
            )
    if log.hvac_w is not None:
        e_hvac = float(np.sum(step_mean(log.hvac_w))) / J_PER_WH
        if log.measured_wh > 0 and e_hvac > 0.6 * log.measured_wh:
            flags.append(
                f"HVAC energy implausible: {e_hvac:.0f} Wh is {e_hvac / log.measured_wh:.0%} of the battery's "
                f"{log.measured_wh:.0f} Wh"
            )
    object.__setattr__(log, "quality", tuple(flags))
    return log


#: Quality findings that keep a trip out of a fit by default (its data contradict themselves).
IMPLAUSIBLE_PREFIXES = ("heating power implausible", "HVAC energy implausible", "covers only")


def implausible(log) -> list[str]:
    """The quality findings that make a trip unfit to fit on (it is still predicted)."""
    return [q for q in log.quality if q.startswith(IMPLAUSIBLE_PREFIXES)]
