"""Logged-drive cases for benchmarks/bench.py (imported through its registration point).

``logs_import_fit_1h``: ``willans_core.logs.read_log`` on a one-hour 10 Hz log in the raw TUM form
(``;``-separated Latin-1, 48 columns; TripB03 repeated with its time shifted, 36,000 rows) and
``logfit.fit_logs`` on it. Target 0.5 s. Its same-run reference ``pandas_lstsq_1h`` is the plain way:
``pandas.read_csv``, a groupby to whole seconds, the same design in numpy and ``numpy.linalg.lstsq``.

``logs_fit_47``: ``fit_logs`` over the 47 shipped TUM trips, already imported: the fit, 47
leave-one-trip-out fits and 200 bootstrap resamples. Target 2 s. Reference ``lstsq_47``: one plain
per-second ``lstsq`` over the same trips (no bounds, no intervals, no cross-validation).
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

TUM = REPO_ROOT / "assets" / "real_world" / "tum_bmw_i3"
VEHICLE = "epa-2014-bmx-vx51000-0"
ONE_HOUR_ROWS = 36_000


def one_hour_log() -> bytes:
    """TripB03's 10 Hz rows repeated (time shifted) to one hour: the raw TUM form, Latin-1, ``;``."""
    text = (TUM / "raw" / "TripB03.csv").read_bytes().decode("latin-1")
    lines = text.splitlines()
    header, rows = lines[0], lines[1:]
    period = float(rows[-1].split(";", 1)[0]) + 0.1
    out = [header]
    k = 0
    while len(out) <= ONE_HOUR_ROWS:
        for row in rows:
            t, rest = row.split(";", 1)
            out.append(f"{float(t) + k * period:.1f};{rest}")
            if len(out) > ONE_HOUR_ROWS:
                break
        k += 1
    return ("\n".join(out) + "\n").encode("latin-1")


def _setup_import_fit(settings):
    from willans_core.logfit import fit_logs
    from willans_core.logs import read_log
    from willans_core.vehicles import load_vehicle

    data, vehicle = one_hour_log(), load_vehicle(VEHICLE)

    def run():
        log = read_log(data, name="one_hour.csv")
        return fit_logs([log], vehicle, resamples=0)

    return run


def _setup_pandas_lstsq(settings):
    import numpy as np
    import pandas as pd

    from willans_core.units import G_MPS2
    from willans_core.vehicles import load_vehicle

    data, vehicle = one_hour_log(), load_vehicle(VEHICLE)
    a_n, b, c = vehicle.road_load_si
    m = vehicle.test_mass_kg

    def run():
        df = pd.read_csv(io.BytesIO(data), sep=";", encoding="latin-1")
        df["p"] = df["Battery Voltage [V]"] * -df["Battery Current [A]"]
        df["hvac"] = 1000 * (df["Heating Power CAN [kW]"] + df["AirCon Power [kW]"])
        s = df.groupby(np.floor(df["Time [s]"] + 1e-9).astype(int))[
            ["Velocity [km/h]", "Elevation [m]", "p", "hvac"]
        ].mean()
        v = s["Velocity [km/h]"].to_numpy() / 3.6
        va, acc = 0.5 * (v[1:] + v[:-1]), np.diff(v)
        dh = np.diff(s["Elevation [m]"].to_numpy())
        p_tr = a_n * va + b * va**2 + c * va**3 + 1.04 * m * acc * va + m * G_MPS2 * dh
        y = 0.5 * (s["p"].to_numpy()[1:] + s["p"].to_numpy()[:-1]) - 0.5 * (
            s["hvac"].to_numpy()[1:] + s["hvac"].to_numpy()[:-1]
        )
        x = np.stack(
            [np.maximum(p_tr, 0), np.where(va > 2.2352, np.minimum(p_tr, 0), 0), (va > 0) * 1.0, np.ones_like(va)], 1
        )
        return np.linalg.lstsq(x, y, rcond=None)[0]

    return run


_STATE: dict = {}


def _logs47():
    if "logs" not in _STATE:
        from willans_core.logs import read_log

        _STATE["logs"] = [read_log(p.read_bytes(), name=p.stem) for p in sorted((TUM / "1hz").glob("Trip*.csv"))]
    return _STATE["logs"]


def _setup_fit47(settings):
    from willans_core.logfit import fit_logs
    from willans_core.vehicles import load_vehicle

    logs, vehicle = _logs47(), load_vehicle(VEHICLE)
    return lambda: fit_logs(logs, vehicle)


def _setup_lstsq47(settings):
    import numpy as np

    from willans_core.logfit import design
    from willans_core.vehicles import load_vehicle

    vehicle = load_vehicle(VEHICLE)
    rows = [design(log, vehicle)[:2] for log in _logs47()]
    x = np.vstack([r[0] for r in rows])
    y = np.concatenate([r[1] for r in rows])
    return lambda: np.linalg.lstsq(x, y, rcond=None)


def register(cases) -> None:
    """Append the logged-drive cases to bench.py's list."""
    from benchmarks.bench import Case

    cases += [
        Case(
            "logs_import_fit_1h",
            setup=_setup_import_fit,
            target_s=0.5,
            unit="ms",
            group="core",
            warmup=1,
            min_runs=3,
            reference="pandas_lstsq_1h",
            ratio="cost",
            description="read_log + fit_logs on a 1-hour 10 Hz raw TUM log (36,000 rows, 48 columns, Latin-1)",
        ),
        Case(
            "pandas_lstsq_1h",
            setup=_setup_pandas_lstsq,
            unit="ms",
            counted=False,
            group="baseline",
            warmup=1,
            min_runs=3,
            description="baseline: pandas.read_csv + groupby to 1 Hz + numpy lstsq on the same log",
        ),
        Case(
            "logs_fit_47",
            setup=_setup_fit47,
            target_s=2.0,
            unit="ms",
            group="core",
            warmup=1,
            min_runs=3,
            reference="lstsq_47",
            ratio="cost",
            description="fit_logs on the 47 TUM trips: fit, 47 leave-one-out fits, 200 bootstrap resamples",
        ),
        Case(
            "lstsq_47",
            setup=_setup_lstsq47,
            unit="ms",
            counted=False,
            group="baseline",
            description="baseline: one numpy lstsq on every second of the 47 trips (no bounds, intervals or LOO)",
        ),
    ]
