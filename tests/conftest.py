"""Shared fixtures of the core's tests (the thesis vehicles and the EPA cycles, loaded once) and the
hypothesis profile every run uses.

Hypothesis profile ``willans``: derandomised (the examples come from a fixed seed derived from each
test, so a run on CI and on a laptop try the same inputs and a pass is repeatable), no per-example
deadline (a loaded 2-core machine makes wall-clock deadlines flaky; the suite's time is watched by
the benchmark, not by pass/fail tests), and no example database written into the tree.
``HYPOTHESIS_PROFILE=explore`` selects a randomised profile with more examples for a local bug hunt.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

from willans_core.cycles import load_cycle
from willans_core.vehicles import all_vehicles, load_vehicle

settings.register_profile(
    "willans",
    derandomize=True,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("explore", parent=settings.get_profile("willans"), derandomize=False, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "willans"))


@pytest.fixture(scope="session")
def bmw():
    """The 2017 BMW i3, the thesis's worked example (Tables 4.3, 4.4)."""
    return load_vehicle("bmw-i3-2017")


@pytest.fixture(scope="session")
def tesla():
    """The 2019 Tesla Model X Long Range, the thesis's validation vehicle (Table 4.7)."""
    return load_vehicle("tesla-model-x-lr-2019")


@pytest.fixture(scope="session")
def vehicles():
    """The eight thesis vehicles, in table order."""
    return all_vehicles()


@pytest.fixture(scope="session")
def udds():
    return load_cycle("udds")


@pytest.fixture(scope="session")
def hwfet():
    return load_cycle("hwfet")


@pytest.fixture(scope="session")
def us06():
    return load_cycle("us06")
