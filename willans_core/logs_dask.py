"""Trip sums of many logs on a Dask cluster (``pip install ".[dask]"``).

A fleet's telemetry outgrows one machine, but a fit needs only each trip's
:class:`~willans_core.logfit.TripSums`, a few dozen numbers. Given a
``dask.distributed`` client and a directory, a glob or a list of CSV (TSV,
``;``) or Parquet files, :func:`trip_sums_on_cluster` reads and reduces each
file on a worker and returns the per-file sums, which add up to the total
exactly as on one machine; :func:`fit_on_cluster` then fits them with
:func:`~willans_core.logfit.fit_logs` (bootstrap and leave-one-out included).

Dask is imported only inside these functions: without it, the rest of the
library works, and calling them raises an ImportError that says how to
install it.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .errors import CycleDataError
from .logfit import LogsFitReport, TripSums, fit_logs, trip_sums
from .logs import TripLog, read_log, read_log_columns
from .vehicles import Vehicle

#: File endings read as Parquet; everything else is read as a text log.
PARQUET_SUFFIXES = (".parquet", ".pq")
#: File endings a directory is searched for.
LOG_SUFFIXES = (".csv", ".tsv", ".txt", *PARQUET_SUFFIXES)


@dataclass(frozen=True, kw_only=True)
class TripSummary:
    """What a worker sends back for one file: its name, data-quality findings, distance and sums."""

    name: str
    quality: tuple[str, ...]
    distance_m: float
    sums: TripSums


def log_files(source: str | os.PathLike | Sequence[str | os.PathLike]) -> list[str]:
    """The log files of a directory (its ``*.csv``, ``*.tsv``, ``*.txt``, ``*.parquet``), a glob or a list, sorted."""
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if path.is_dir():
            files = sorted(str(p) for p in path.iterdir() if p.suffix.lower() in LOG_SUFFIXES and p.is_file())
        else:
            files = sorted(glob.glob(str(source))) if any(c in str(source) for c in "*?[") else [str(source)]
    else:
        files = [str(p) for p in source]
    if not files:
        raise CycleDataError(f"no log files in {str(source)[:200]!r}; expected CSV, TSV or Parquet files")
    return files


def read_any(path: str, *, sign: str = "auto") -> TripLog:
    """Read one CSV/TSV/``;`` or Parquet log file."""
    name = os.path.basename(path)
    if path.lower().endswith(PARQUET_SUFFIXES):
        import pyarrow.parquet as pq  # type: ignore[import-untyped]  # an extra of the [dask] install

        table = pq.read_table(path)
        columns = [table.column(i).to_numpy(zero_copy_only=False) for i in range(table.num_columns)]
        return read_log_columns(table.column_names, columns, name=name, sign=sign)
    return read_log(Path(path).read_bytes(), name=name, sign=sign)


def summarise_file(path: str, vehicle: Vehicle, *, extra_mass_kg: float = 0.0, sign: str = "auto") -> TripSummary:
    """Read one file and reduce it to its sums (what each worker runs)."""
    log = read_any(path, sign=sign)
    sums = trip_sums(log, vehicle, extra_mass_kg=extra_mass_kg)
    return TripSummary(name=log.name, quality=log.quality, distance_m=log.distance_m, sums=sums)


def trip_sums_on_cluster(
    client, source, vehicle: Vehicle, *, extra_mass_kg: float = 0.0, sign: str = "auto"
) -> list[TripSummary]:
    """Each file's :class:`TripSummary`, computed on the cluster behind ``client``, in file order.

    Parameters
    ----------
    client : dask.distributed.Client
        The cluster to run on.
    source : str, path or sequence of them
        A directory, a glob (``logs/*.parquet``) or a list of files.
    vehicle : Vehicle
        Road load and test mass of the car that drove the trips.
    extra_mass_kg : float
        Driver and load on top of the test mass [kg].
    sign : str
        Sign convention of battery current (see :func:`~willans_core.logs.read_log`).

    Returns
    -------
    list of TripSummary
    """
    files = log_files(source)
    futures = client.map(summarise_file, files, vehicle=vehicle, extra_mass_kg=extra_mass_kg, sign=sign, pure=False)
    return client.gather(futures)


def total(summaries: Sequence[TripSummary]) -> TripSums:
    """The sums of all trips: what a fit on all of them needs."""
    out = summaries[0].sums
    for s in summaries[1:]:
        out = out + s.sums
    return out


def fit_on_cluster(
    client, source, vehicle: Vehicle, *, extra_mass_kg: float = 0.0, sign: str = "auto", **fit_options
) -> LogsFitReport:
    """:func:`~willans_core.logfit.fit_logs` on the per-file sums computed on the cluster."""
    summaries = trip_sums_on_cluster(client, source, vehicle, extra_mass_kg=extra_mass_kg, sign=sign)
    return fit_logs(summaries, vehicle, extra_mass_kg=extra_mass_kg, sums=[s.sums for s in summaries], **fit_options)
