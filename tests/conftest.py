"""Shared fixtures of the core's tests: the thesis vehicles and the EPA cycles, loaded once."""

from __future__ import annotations

import pytest

from willans_core.cycles import load_cycle
from willans_core.vehicles import all_vehicles, load_vehicle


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
