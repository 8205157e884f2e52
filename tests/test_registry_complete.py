"""Adding a parameter to the registry (willans_core/params.py) is one entry: every table of it follows.

A dummy tuned parameter is added to a copy of the registry; each table built from the registry must
gain exactly that parameter, named and scaled as its entry says. The Tune panel's parameter list is
the keys of the controls it is sent (no list of names in tune.js).
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pytest

from ui import components, fit_messages, services, tune_component, uncertainty_figures
from willans_core import uncertainty
from willans_core.params import PARAMS, REGISTRY

ROOT = Path(__file__).resolve().parents[1]
DUMMY = replace(
    PARAMS["offset_w"],
    name="dummy_w",
    public_name="dummy_w",
    label="dummy load",
    symbol="P_dummy",
    help="A load made up for this test.",
    url_key="dummy_w",
    cli_flag="--dummy-w",
)
EXTENDED = (*REGISTRY, DUMMY)

#: Each table built from a registry, and what it must hold for the dummy.
TABLES = {
    "uncertainty labels": (uncertainty.quantity_labels, "dummy load [W]"),
    "uncertainty figures' display": (uncertainty_figures.display_table, ("dummy load", "W", 1.0, 0)),
    "sidebar lock labels": (components.lock_labels, "dummy load"),
    "chart labels": (services.display_table, ("dummy load", "W", 1.0)),
}


@pytest.mark.parametrize("name", TABLES)
def test_a_new_parameter_reaches_every_table(name):
    build, expected = TABLES[name]
    real, extended = build(REGISTRY), build(EXTENDED)
    assert set(extended) - set(real) == {"dummy_w"}, name
    assert extended["dummy_w"] == expected
    assert {k: v for k, v in extended.items() if k != "dummy_w"} == real  # the others unchanged


def test_a_new_parameter_reaches_the_tune_panel():
    controls = tune_component._controls(EXTENDED)
    assert list(controls) == [*(p.name for p in REGISTRY if p.tuned), "dummy_w"]
    assert controls["dummy_w"]["label"] == "dummy load" and controls["dummy_w"]["help"] == DUMMY.help
    # The panel is sent its parameter list with the specs, and tune.js names no parameter list of its own.
    script = (tune_component.FRONTEND / "tune.js").read_text(encoding="utf-8")
    assert not re.search(r"\[\s*\"marginal_efficiency\"\s*,", script)
    assert "S.data.tuned" in script


def test_the_panel_is_sent_the_registrys_parameter_list():
    import json

    from willans_core import load_cycle, load_vehicle

    blob, _id = tune_component.panel_data(load_vehicle("bmw-i3-2017"), load_cycle("udds"), 5 * 0.44704, 1e9)
    data = json.loads(blob)
    assert data["tuned"] == [p.name for p in REGISTRY if p.tuned] == list(data["controls"])


def test_fit_messages_name_a_new_parameter_from_its_entry(monkeypatch):
    from willans_core.fitting import BoundHit

    monkeypatch.setattr(fit_messages, "PARAMS", {p.name: p for p in EXTENDED})
    hit = BoundHit(parameter="dummy_w", kind="hard-upper", value=2000.0, limit=2000.0)
    assert fit_messages.bound_text(hit) == f"{DUMMY.display_label} at its hard upper limit 2000 W"
