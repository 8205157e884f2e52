"""Drive cycles at 1 Hz: built-in EPA traces, user CSV files, statistics.

A cycle is speeds ``v[0..N]`` at times ``t[0..N]``; work is done per step
``n = 1..N`` (docs/METHOD.md §1). A cycle may count only some of its steps: the EPA
reports US06 in two parts (US06 City = bags 1 + 3, US06 Highway = bag 2), and
each part's energy per mile comes from the steps of one run of the whole
cycle. ``Cycle.step_mask`` says which steps count.
"""

from __future__ import annotations

import contextvars
import csv
import io
import math
import re
from dataclasses import dataclass, field
from functools import cache, cached_property
from pathlib import Path

import numpy as np

from .assets import ASSETS_DIR
from .errors import AssetError, CycleDataError, UnknownIdError
from .limits import MAX_CYCLE_FILE_MB, MIN_CYCLE_DISTANCE_M
from .units import G_MPS2, M_PER_MI, MPS_PER_KMH, MPS_PER_MPH, ROTATING_INERTIA_FACTOR

#: Highest plausible speed in a cycle [m/s] (250 km/h).
MAX_PLAUSIBLE_SPEED_MPS = 250.0 * MPS_PER_KMH
#: Highest plausible acceleration or deceleration magnitude [m/s²].
MAX_PLAUSIBLE_ACCEL_MPS2 = 10.0
#: Most samples a user cycle may have (about 28 h at 1 Hz).
MAX_SAMPLES = 100_000
#: Largest cycle file read by path [bytes] (willans_core.limits; an upload's limit is the server's maxUploadSize).
MAX_FILE_BYTES = MAX_CYCLE_FILE_MB * 2**20
#: False while a file read by path is parsed: its messages then name lines and columns, never its text.
_QUOTE_CONTENT: contextvars.ContextVar[bool] = contextvars.ContextVar("willans_quote_cycle_content", default=True)
#: US06 bag boundaries [s]: bag 2 ("Highway") is the steps ending in (130, 495].
US06_HIGHWAY_START_S = 130.0
US06_HIGHWAY_END_S = 495.0

CYCLES_DIR = ASSETS_DIR / "cycles"

_SPEED_UNITS = {
    "mph": MPS_PER_MPH,
    "km/h": MPS_PER_KMH,
    "m/s": 1.0,
}
# Spellings accepted in a header for each unit.
_UNIT_PATTERNS = (
    ("mph", re.compile(r"\bmph\b|mi/h|miles? per hour")),
    ("km/h", re.compile(r"km/h|\bkmh\b|\bkph\b|km per hour|kilometers? per hour|kilometres? per hour")),
    ("m/s", re.compile(r"m/s|\bmps\b|metres? per second|meters? per second")),
)
_TIME_PATTERN = re.compile(r"^(t|sec|secs|seconds|s)\b|\btime\b")
_OTHER_TIME_UNITS = re.compile(r"\b(ms|msec|milliseconds?|min|mins|minutes?|h|hr|hrs|hours?)\b")
_SPEED_PATTERN = re.compile(r"speed|velocity|\bv\b|mph|km/h|kmh|kph|m/s|mps")


@dataclass(frozen=True, kw_only=True)
class CycleStats:
    """Summary of a cycle (the Table 3.1 columns and more).

    All values refer to the counted steps (the part, for US06 City/Highway).
    """

    duration_s: float
    distance_mi: float
    average_speed_mph: float
    max_speed_mph: float
    peak_accel_mps2: float
    peak_decel_mps2: float
    idle_s: float
    moving_s: float
    stops: int

    def to_dict(self) -> dict:
        """Return the statistics as a plain dict."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


@dataclass(frozen=True, kw_only=True, eq=False)
class Cycle:
    """A 1 Hz speed trace.

    Parameters
    ----------
    cycle_id : str
        Short id (``udds``) or, for a user file, its name.
    name : str
        Human-readable name.
    time_s : ndarray, shape (N+1,)
        Sample times [s], strictly increasing, starting at 0.
    speed_mps : ndarray, shape (N+1,)
        Sample speeds [m/s], non-negative.
    step_mask : ndarray of bool, shape (N,)
        Steps that count toward this cycle's energies and statistics.
    description : str
        One line for listings.
    notes : tuple of str
        What was done to the input (resampling, time shift, decimal commas).
    built_in : bool
        True for the shipped cycles (user files never carry EPA measurements).
    grade_sin : ndarray, shape (N,), optional
        Road grade per step as ``sin θ`` (rise over path length), for logged
        drives; ``None`` for a flat road. It enters the backward model as the
        equivalent acceleration ``g·sin θ / f_i`` in :attr:`kinematic_basis`, so
        ``m·f_i·(a + g·sin θ/f_i)·v = m·f_i·a·v + m·g·sin θ·v``, Eq. (3.1).
    """

    cycle_id: str
    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    step_mask: np.ndarray
    description: str = ""
    notes: tuple[str, ...] = field(default=())
    built_in: bool = False
    grade_sin: np.ndarray | None = None

    def __post_init__(self):
        for name in ("time_s", "speed_mps", "step_mask", "grade_sin"):
            if getattr(self, name) is None:
                continue
            arr = np.array(getattr(self, name), dtype=bool if name == "step_mask" else float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def resampled(self) -> bool:
        """True when the input was resampled to 1 Hz."""
        return any(note.startswith("resampled") for note in self.notes)

    @cached_property
    def dt_s(self) -> np.ndarray:
        """Step durations [s], shape (N,)."""
        return _readonly(np.diff(self.time_s))

    @cached_property
    def step_speed_mps(self) -> np.ndarray:
        """Step speed ``v_avg[n] = (v[n] + v[n-1]) / 2`` [m/s], Eq. (3.4)."""
        return _readonly(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1]))

    @cached_property
    def step_accel_mps2(self) -> np.ndarray:
        """Step acceleration ``(v[n] - v[n-1]) / Δt`` [m/s²], Eq. (3.5)."""
        return _readonly(np.diff(self.speed_mps) / self.dt_s)

    @cached_property
    def moving(self) -> np.ndarray:
        """Steps in which the vehicle moves (``v_avg > 0``), shape (N,)."""
        return _readonly(self.step_speed_mps > 0.0)

    @cached_property
    def kinematic_basis(self) -> np.ndarray:
        """Rows ``v, v², v³, a·v`` per step, shape (4, N).

        Tractive power is a linear combination of them (``A, B, C, m·f_i``), Eq. (3.3)-(3.7).
        With a per-step grade the last row is ``(a + g·sin θ/f_i)·v``, so the same coefficients
        add the grade force ``m·g·sin θ``, Eq. (3.1).
        """
        v = self.step_speed_mps
        accel = self.step_accel_mps2
        if self.grade_sin is not None:
            accel = accel + G_MPS2 * self.grade_sin / ROTATING_INERTIA_FACTOR
        return _readonly(np.stack([v, v * v, v * v * v, accel * v]))

    @cached_property
    def step_weight_s(self) -> np.ndarray:
        """Weight of each step in the cycle's sums: Δt [s] for counted steps, else 0."""
        return _readonly(np.where(self.step_mask, self.dt_s, 0.0))

    @cached_property
    def unit_weights(self) -> bool:
        """True when every counted step lasts 1 s (sums of weights are step counts)."""
        counted = self.dt_s[self.step_mask]
        return bool(np.all(counted == 1.0))

    @cached_property
    def _cutoff_weights(self) -> dict:
        return {}

    def cutoff_weights(self, cutoff_mps: float) -> np.ndarray:
        """Weights ``Δt·(v_avg > cutoff)`` of the counted steps, shape (N,) (cached per cutoff)."""
        cache = self._cutoff_weights
        out = cache.get(cutoff_mps)
        if out is None:
            w = self.step_weight_s
            out = _readonly(w * (self.step_speed_mps > cutoff_mps))
            if len(cache) < 64:
                cache[cutoff_mps] = out
        return out

    @cached_property
    def duration_s(self) -> float:
        """Time of the counted steps [s]."""
        return float(self.dt_s[self.step_mask].sum())

    @cached_property
    def distance_m(self) -> float:
        """Distance of the counted steps ``Σ v_avg·Δt`` [m]."""
        return float((self.step_speed_mps * self.dt_s)[self.step_mask].sum())

    @property
    def distance_mi(self) -> float:
        """Distance of the counted steps [mi]."""
        return self.distance_m / M_PER_MI

    @cached_property
    def idle_s(self) -> float:
        """Time of counted steps standing still [s]."""
        return float(self.dt_s[self.step_mask & ~self.moving].sum())

    @cached_property
    def stats(self) -> CycleStats:
        """Statistics of the counted steps."""
        mask = self.step_mask
        accel = self.step_accel_mps2[mask]
        # Samples at either end of a counted step.
        sample_mask = np.zeros(self.speed_mps.shape, dtype=bool)
        sample_mask[1:] |= mask
        sample_mask[:-1] |= mask
        moving = self.moving & mask
        # A stop is a counted idle step that follows a moving step.
        starts_idle = ~self.moving[1:] & self.moving[:-1] & mask[1:]
        return CycleStats(
            duration_s=self.duration_s,
            distance_mi=self.distance_mi,
            average_speed_mph=(self.distance_m / self.duration_s) / MPS_PER_MPH,
            max_speed_mph=float(self.speed_mps[sample_mask].max()) / MPS_PER_MPH,
            peak_accel_mps2=float(max(accel.max(), 0.0)),
            peak_decel_mps2=float(min(accel.min(), 0.0)),
            idle_s=self.idle_s,
            moving_s=float(self.dt_s[moving].sum()),
            stops=int(starts_idle.sum()),
        )


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, kw_only=True)
class _BuiltIn:
    file: str
    unit: str
    name: str
    description: str
    part: str | None = None


BUILT_IN_CYCLES: dict[str, _BuiltIn] = {
    "udds": _BuiltIn(
        file="udds.csv",
        unit="mph",
        name="UDDS (EPA City)",
        description="Urban Dynamometer Driving Schedule, EPA 'City' test, 1369 s, 7.45 mi",
    ),
    "hwfet": _BuiltIn(
        file="hwfet.csv",
        unit="mph",
        name="HWFET (EPA Highway)",
        description="Highway Fuel Economy Test, EPA 'Highway' test, 765 s, 10.26 mi",
    ),
    "us06": _BuiltIn(
        file="us06.csv",
        unit="mph",
        name="US06",
        description="US06 Supplemental FTP, aggressive driving, 600 s, 8.01 mi",
    ),
    "us06-city": _BuiltIn(
        file="us06.csv",
        unit="mph",
        name="US06 City (bags 1+3)",
        description="City part of US06: steps ending at t <= 130 s and t > 495 s, 1.77 mi",
        part="city",
    ),
    "us06-highway": _BuiltIn(
        file="us06.csv",
        unit="mph",
        name="US06 Highway (bag 2)",
        description="Highway part of US06: steps ending in 130 < t <= 495 s, 6.24 mi",
        part="highway",
    ),
    "ftp75": _BuiltIn(
        file="ftp75.csv",
        unit="mph",
        name="FTP-75",
        description="Federal Test Procedure, UDDS plus a repeat of its first 505 s, 1874 s, 11.04 mi",
    ),
    "sc03": _BuiltIn(
        file="sc03.csv",
        unit="mph",
        name="SC03",
        description="SFTP air-conditioning cycle, 600 s, 3.58 mi",
    ),
    "nycc": _BuiltIn(
        file="nycc.csv",
        unit="mph",
        name="NYCC",
        description="New York City Cycle, low-speed stop-and-go, 598 s, 1.18 mi",
    ),
    "wltc3b": _BuiltIn(
        file="wltc3b.csv",
        unit="km/h",
        name="WLTC class 3b",
        description="Worldwide harmonised light vehicle test cycle, class 3b, 1800 s, 14.46 mi",
    ),
}


def cycle_ids() -> list[str]:
    """Return the ids of the built-in cycles."""
    return list(BUILT_IN_CYCLES)


@cache
def load_cycle(cycle_id: str) -> Cycle:
    """Load a built-in cycle by id.

    Raises
    ------
    UnknownIdError
        If ``cycle_id`` is not a built-in cycle.
    AssetError
        If the shipped file is missing or corrupt.
    """
    spec = BUILT_IN_CYCLES.get(cycle_id)
    if spec is None:
        raise UnknownIdError(f"unknown cycle {cycle_id!r}; allowed: {', '.join(BUILT_IN_CYCLES)}")
    path = CYCLES_DIR / spec.file
    try:
        text = path.read_text(encoding="utf-8")
        time_s, speed_mps, _notes = _parse_text(text, spec.file)
    except OSError as exc:
        raise AssetError(f"cycle asset {path} cannot be read: {exc}") from exc
    except CycleDataError as exc:
        raise AssetError(f"cycle asset {path} is corrupt: {exc}") from exc
    mask = np.ones(time_s.size - 1, dtype=bool)
    if spec.part is not None:
        end_t = time_s[1:]
        highway = (end_t > US06_HIGHWAY_START_S) & (end_t <= US06_HIGHWAY_END_S)
        mask = highway if spec.part == "highway" else ~highway
    return Cycle(
        cycle_id=cycle_id,
        name=spec.name,
        time_s=time_s,
        speed_mps=speed_mps,
        step_mask=mask,
        description=spec.description,
        built_in=True,
    )


def load_cycle_or_file(id_or_path: str) -> Cycle:
    """Load a built-in cycle by id, or else a user CSV file by path.

    A file read by path is never quoted in an error: the messages name its line and column, not its
    text (the path may name a file the caller should not see, such as ``/etc/shadow``). A path too
    long or odd for the operating system is an ``UnknownIdError`` like a missing file.
    """
    if id_or_path in BUILT_IN_CYCLES:
        return load_cycle(id_or_path)
    shown = _short(id_or_path, 80)
    path = Path(id_or_path)
    try:
        is_file = path.is_file()
    except (OSError, ValueError):  # a name longer than the system allows (ENAMETOOLONG), a NUL byte
        is_file = False
    if not is_file:
        raise UnknownIdError(
            f"cycle {shown} is neither a built-in id ({', '.join(BUILT_IN_CYCLES)}) nor a readable CSV file"
        )
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise CycleDataError(f"cycle file {shown} is {size} bytes; a cycle CSV is at most {MAX_FILE_BYTES} bytes")
        data = path.read_bytes()
    except OSError as exc:
        raise CycleDataError(f"cannot read cycle file {shown} ({exc.strerror or type(exc).__name__})") from None
    token = _QUOTE_CONTENT.set(False)
    try:
        return cycle_from_csv(data, name=path.name[:80])
    finally:
        _QUOTE_CONTENT.reset(token)


def cycle_from_csv(data: bytes | str, *, name: str = "uploaded cycle") -> Cycle:
    """Build a cycle from a user's CSV file.

    The file needs a time column (seconds) and a speed column whose header
    names its unit: mph, km/h or m/s (``time_s,speed_mph`` for example).
    Comma, semicolon or tab separated; semicolon or tab files may use decimal
    commas. Time steps that are not 1 s are resampled to 1 Hz by linear
    interpolation, and ``Cycle.notes`` says so.

    Raises
    ------
    CycleDataError
        With a message naming what is wrong and what is allowed.
    """
    if isinstance(data, bytes):
        if b"\x00" in data[:4096]:
            raise CycleDataError(f"{name}: this is a binary file, not a CSV text file")
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            try:
                text = data.decode("latin-1")
            except UnicodeDecodeError as exc:  # pragma: no cover - latin-1 decodes all bytes
                raise CycleDataError(f"{name}: cannot decode the file as text") from exc
    else:
        text = data.lstrip("\ufeff")
    time_s, speed_mps, notes = _parse_text(text, name)
    mask = np.ones(time_s.size - 1, dtype=bool)
    return Cycle(
        cycle_id=name,
        name=name,
        time_s=time_s,
        speed_mps=speed_mps,
        step_mask=mask,
        description=f"user cycle from {name}",
        notes=tuple(notes),
    )


def _parse_text(text: str, name: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Parse and validate CSV text into (time_s, speed_mps, notes)."""
    notes: list[str] = []
    numbered = [(no, line) for no, line in enumerate(text.splitlines(), 1) if line.strip()]
    lines = [line for _, line in numbered]
    # File line number of each data row (blank lines are skipped but counted).
    line_nos = [no for no, _ in numbered[1:]]
    if not lines:
        raise CycleDataError(f"{name}: the file is empty; expected a header such as 'time_s,speed_mph' and rows")
    if len(lines) - 1 > MAX_SAMPLES:
        raise CycleDataError(
            f"{name}: {len(lines) - 1} rows is more than the {MAX_SAMPLES} samples allowed "
            f"(about {MAX_SAMPLES // 3600} h at 1 Hz)"
        )
    header_line = lines[0]
    delimiter = _delimiter(header_line)
    reader = csv.reader(io.StringIO("\n".join(lines)), delimiter=delimiter)
    try:
        rows = list(reader)
    except csv.Error as exc:  # a field longer than csv.field_size_limit(), or a stray NUL
        line_no = numbered[min(reader.line_num, len(numbered)) - 1][0] if numbered else 0
        longest = max((len(line) for line in lines), default=0)
        reason = (
            f"a field is longer than {csv.field_size_limit()} characters (the longest line has {longest})"
            if "field larger" in str(exc)
            else str(exc)
        )
        raise CycleDataError(
            f"{name}: line {line_no}: {reason}; a cycle CSV holds short numeric fields such as '12.5'"
        ) from None
    # Underscores separate words in headers such as 'speed_mph'.
    header = [cell.strip().lower().replace("_", " ") for cell in rows[0]]
    time_col, speed_col, unit = _columns(header, name)
    body = rows[1:]
    if len(body) < 2:
        raise CycleDataError(f"{name}: {len(body)} data row(s); a cycle needs at least 2 samples")
    decimal_comma = delimiter != "," and any("," in cell for row in body for cell in row)
    if decimal_comma:
        notes.append("read decimal commas as decimal points")
    time_s = np.empty(len(body))
    speed = np.empty(len(body))
    for i, row in enumerate(body):
        line_no = line_nos[i]
        if len(row) <= max(time_col, speed_col):
            raise CycleDataError(
                f"{name}: line {line_no} has {len(row)} column(s); expected a value in "
                f"column {time_col + 1} (time) and column {speed_col + 1} (speed)"
            )
        time_s[i] = _number(row[time_col], name, line_no, "time", decimal_comma)
        speed[i] = _number(row[speed_col], name, line_no, "speed", decimal_comma)
    speed_mps = speed * _SPEED_UNITS[unit]
    _validate(time_s, speed_mps, name, unit, line_nos)
    if time_s[0] != 0.0:
        notes.append(f"shifted time to start at 0 (file starts at {time_s[0]:g} s)")
        time_s = time_s - time_s[0]
    dt = np.diff(time_s)
    if not np.allclose(dt, 1.0, rtol=0.0, atol=1e-9):
        if time_s[-1] + 1.0 > MAX_SAMPLES:
            raise CycleDataError(
                f"{name}: resampling {time_s[-1]:g} s to 1 Hz gives more than the {MAX_SAMPLES} samples allowed "
                f"(about {MAX_SAMPLES // 3600} h at 1 Hz)"
            )
        n_steps = int(math.floor(time_s[-1] + 1e-9))
        if n_steps < 1:
            raise CycleDataError(
                f"{name}: the cycle lasts {time_s[-1]:g} s; at least 1 s is needed to resample to 1 Hz"
            )
        new_t = np.arange(n_steps + 1, dtype=float)
        speed_mps = np.interp(new_t, time_s, speed_mps)
        notes.append(
            f"resampled to 1 Hz by linear interpolation (time steps were {dt.min():g} to {dt.max():g} s; "
            f"{time_s.size} samples became {new_t.size})"
        )
        time_s = new_t
    distance_m = float(np.sum(0.5 * (speed_mps[1:] + speed_mps[:-1]) * np.diff(time_s)))
    if 0.0 < distance_m < MIN_CYCLE_DISTANCE_M:
        raise CycleDataError(
            f"{name}: the cycle covers {distance_m:.3g} m; a cycle that moves must cover at least "
            f"{MIN_CYCLE_DISTANCE_M:g} m for an energy per mile (one that stands still, all speeds 0, is allowed)"
        )
    return time_s, speed_mps, notes


def _delimiter(header_line: str) -> str:
    for candidate in (",", ";", "\t"):
        if candidate in header_line:
            return candidate
    return ","


def _columns(header: list[str], name: str) -> tuple[int, int, str]:
    allowed = "a time column in seconds and a speed column with its unit in the header, e.g. 'time_s,speed_mph' (units: mph, km/h, m/s)"
    time_col = next((i for i, h in enumerate(header) if _TIME_PATTERN.search(h)), None)
    if time_col is None:
        raise CycleDataError(f"{name}: no time column in header {_header_repr(header)}; expected {allowed}")
    if _OTHER_TIME_UNITS.search(header[time_col]):
        raise CycleDataError(
            f"{name}: the time column {header[time_col]!r} is not in seconds; give time in seconds (e.g. 'time_s')"
        )
    speed_col = next((i for i, h in enumerate(header) if i != time_col and _SPEED_PATTERN.search(h)), None)
    if speed_col is None:
        raise CycleDataError(f"{name}: no speed column in header {_header_repr(header)}; expected {allowed}")
    head = header[speed_col]
    unit = next((u for u, pattern in _UNIT_PATTERNS if pattern.search(head)), None)
    if unit is None:
        raise CycleDataError(
            f"{name}: the speed column {_short(head)} does not name its unit; put mph, km/h or m/s in the header "
            "(e.g. 'speed_mph', 'speed (km/h)', 'speed_mps')"
        )
    return time_col, speed_col, unit


def _header_repr(header: list[str]) -> str:
    """``repr`` of a header's cells, each cut to 40 characters, at most 12 cells (their count for a file read by path)."""
    if not _QUOTE_CONTENT.get():
        return f"({len(header)} cell(s), not quoted)"
    cells = [c if len(c) <= 40 else c[:40] + "…" for c in header[:12]]
    return repr(cells) + (f" (and {len(header) - 12} more)" if len(header) > 12 else "")


def _short(text: str, limit: int = 40) -> str:
    """``repr`` of a cell, cut to ``limit`` characters (a message quoting a 100,000-character field stays one line).

    Inside ``load_cycle_or_file`` a cell is not quoted at all: "(not quoted)".
    """
    if not _QUOTE_CONTENT.get():
        return "(not quoted)"
    return repr(text if len(text) <= limit else text[:limit] + "…")


def _number(cell: str, name: str, line_no: int, what: str, decimal_comma: bool) -> float:
    text = cell.strip()
    if "_" in text:  # float() would read '1_0' as 10
        raise CycleDataError(f"{name}: line {line_no}: {what} {_short(text)} is not a number")
    if decimal_comma:
        text = text.replace(",", ".")
    try:
        value = float(text)
    except ValueError:
        raise CycleDataError(f"{name}: line {line_no}: {what} {_short(cell.strip())} is not a number") from None
    if not math.isfinite(value):
        raise CycleDataError(
            f"{name}: line {line_no}: {what} is {_short(cell.strip())}; every value must be a finite number"
        )
    return value


def _validate(time_s: np.ndarray, speed_mps: np.ndarray, name: str, unit: str, line_nos: list[int]) -> None:
    dt = np.diff(time_s)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        raise CycleDataError(
            f"{name}: time must strictly increase, but line {line_nos[i + 1]} has t = {time_s[i + 1]:g} s "
            f"after t = {time_s[i]:g} s (duplicated or out-of-order time stamps)"
        )
    neg = np.flatnonzero(speed_mps < 0)
    if neg.size:
        i = int(neg[0])
        raise CycleDataError(
            f"{name}: line {line_nos[i]}: speed {speed_mps[i] / _SPEED_UNITS[unit]:g} {unit} is negative; speeds must be >= 0"
        )
    fast = np.flatnonzero(speed_mps > MAX_PLAUSIBLE_SPEED_MPS)
    if fast.size:
        i = int(fast[0])
        raise CycleDataError(
            f"{name}: line {line_nos[i]}: speed {speed_mps[i] / _SPEED_UNITS[unit]:g} {unit} is implausible; "
            f"the limit is 250 km/h ({MAX_PLAUSIBLE_SPEED_MPS / _SPEED_UNITS[unit]:.4g} {unit}). "
            "Check the unit named in the header."
        )
    accel = np.diff(speed_mps) / dt
    steep = np.flatnonzero(np.abs(accel) > MAX_PLAUSIBLE_ACCEL_MPS2)
    if steep.size:
        i = int(steep[0])
        raise CycleDataError(
            f"{name}: lines {line_nos[i]}-{line_nos[i + 1]}: acceleration {accel[i]:.3g} m/s² is implausible; "
            f"the limit is ±{MAX_PLAUSIBLE_ACCEL_MPS2:g} m/s². Check the time and speed units."
        )
