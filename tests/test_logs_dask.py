"""Per-file trip sums on a Dask cluster (LocalCluster, 2 worker processes) equal the local ones to 1e-9."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from support import REPO_ROOT

from willans_core.logfit import fit_logs, trip_sums
from willans_core.logs import read_log
from willans_core.logs_dask import fit_on_cluster, log_files, read_any, trip_sums_on_cluster
from willans_core.vehicles import load_vehicle

TUM = REPO_ROOT / "assets" / "real_world" / "tum_bmw_i3"
TRIPS = ("TripA09", "TripA15", "TripB05", "TripB11", "TripB13", "TripB33")


@pytest.fixture(scope="module")
def log_dir(tmp_path_factory):
    pa = pytest.importorskip("pyarrow")  # in requirements-dev.txt: the README's command installs it
    import pyarrow.parquet as pq

    d = tmp_path_factory.mktemp("fleet")
    for name in TRIPS[:-1]:
        shutil.copy(TUM / "1hz" / f"{name}.csv", d / f"{name}.csv")
    # One trip as Parquet, with the same column names as the CSV header.
    log = TUM / "1hz" / f"{TRIPS[-1]}.csv"
    lines = log.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    pq.write_table(pa.table({h: rows[:, j] for j, h in enumerate(header)}), d / f"{TRIPS[-1]}.parquet")
    return d


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def test_cluster_sums_equal_the_local_sums(client, log_dir):
    i3 = load_vehicle("epa-2014-bmx-vx51000-0")
    files = log_files(log_dir)
    assert len(files) == len(TRIPS) and files[-1].endswith("TripB33.parquet")
    remote = trip_sums_on_cluster(client, str(log_dir / "*"), i3)
    local = [trip_sums(read_any(f), i3) for f in files]
    assert [s.name for s in remote] == [f.rsplit("/", 1)[-1] for f in files]
    for r, lo in zip(remote, local, strict=True):
        np.testing.assert_allclose(r.sums.xtx, lo.xtx, rtol=1e-9)
        np.testing.assert_allclose(r.sums.xty, lo.xty, rtol=1e-9)
        assert r.sums.measured_j == pytest.approx(lo.measured_j, rel=1e-9)
    # The Parquet trip reads as its CSV twin does.
    twin = trip_sums(read_log((TUM / "1hz" / "TripB33.csv").read_bytes(), name="TripB33.csv"), i3)
    np.testing.assert_allclose(remote[-1].sums.xtx, twin.xtx, rtol=1e-9)
    logs = [read_any(f) for f in files]
    here = fit_logs(logs, i3, resamples=10)
    there = fit_on_cluster(client, log_dir, i3, resamples=10)
    for name in ("marginal_efficiency", "regen_fraction", "offset_w", "accessory_w", "cold_w_per_k"):
        assert there.fit.params.value(name) == pytest.approx(here.fit.params.value(name), rel=1e-9, abs=1e-9)
    assert [t.error_pct for t in there.leave_one_out] == pytest.approx(
        [t.error_pct for t in here.leave_one_out], rel=1e-9
    )
