"""Hostile input on the pages (AppTest): valid custom vehicles never crash a page, links and panel values that
could blow the stack are refused with a message, the regen limit survives the popover, "-0" is shown as 0.

Every test here failed on c061ce6 (the build the adversarial review attacked) except the hypothesis sweep,
which also found the crashes listed in its examples there.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import components, state  # noqa: E402

TIMEOUT = 120
PAGES = [path for path, _label, _icon in components.NAVIGATION]
TUNE = "pages/2_Tune.py"
CRASH = "Something went wrong"


def _run(page: str, query: dict | None = None) -> AppTest:
    at = AppTest.from_file(str(ROOT / page), default_timeout=TIMEOUT)
    for key, value in (query or {}).items():
        at.query_params[key] = value
    return at.run()


def _crashes(at: AppTest) -> list[str]:
    """Uncaught exceptions, and the page's own crash message (ui.components._on_script_error)."""
    return [e.message for e in at.exception] + [e.value for e in at.error if CRASH in e.value]


def _custom_link(**inputs) -> dict:
    return {"vehicle": "custom", "custom": json.dumps({**state.CUSTOM_DEFAULTS, **inputs})}


# ---- custom vehicles inside the accepted ranges ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("page", "inputs"),
    [
        ("pages/8_Label_and_range.py", {"test_mass_kg": 9500.0}),  # the tornado's +10 % mass left 10,000 kg
        ("pages/8_Label_and_range.py", {"test_mass_kg": 320.0}),  # and its -10 % went under 300 kg
        ("pages/8_Label_and_range.py", {"a_lbf": -50.0, "b_lbf_per_mph": -5.0}),  # negative energy per mile
        ("pages/6_Report.py", {"a_lbf": -50.0, "b_lbf_per_mph": -5.0}),
        ("pages/0_Learn.py", {"a_lbf": 0.0, "b_lbf_per_mph": 0.0, "c_lbf_per_mph2": 0.0}),  # no road load: one point
        ("pages/4_Validate.py", {"a_lbf": 0.0, "b_lbf_per_mph": 0.0, "c_lbf_per_mph2": 0.0}),
    ],
)
def test_a_custom_vehicle_the_link_accepts_never_crashes_the_page(page, inputs):
    at = _run(page, _custom_link(**inputs))
    assert not _crashes(at), _crashes(at)
    vehicle, error = state.build_custom_vehicle({**state.CUSTOM_DEFAULTS, **inputs})
    if error is None:  # accepted: the page shows that vehicle
        assert at.session_state[state.VEHICLE] == state.CUSTOM_ID
    else:  # refused: the link's notice says why, naming the rule
        assert any("road load" in w.value for w in at.warning), [w.value for w in at.warning]


def test_a_road_load_that_pushes_the_car_is_refused_with_the_rule():
    _vehicle, error = state.build_custom_vehicle({**state.CUSTOM_DEFAULTS, "a_lbf": -50.0, "b_lbf_per_mph": -5.0})
    assert error is not None and "must be positive at every speed" in error
    _vehicle, error = state.build_custom_vehicle(
        {**state.CUSTOM_DEFAULTS, "a_lbf": 0.0, "b_lbf_per_mph": 0.0, "c_lbf_per_mph2": 0.0}
    )
    assert error is not None and "0 lbf" in error


_custom_inputs = st.fixed_dictionaries(
    {
        "name": st.text(max_size=30),
        "a_lbf": st.floats(-50.0, 500.0),
        "b_lbf_per_mph": st.floats(-5.0, 10.0),
        "c_lbf_per_mph2": st.floats(0.0, 1.0),
        "test_mass_kg": st.floats(300.0, 10_000.0),
        "energy_unit": st.sampled_from(["MPGe", "Wh/mi"]),
        "city": st.floats(10.0, 500.0),
        "highway": st.floats(10.0, 500.0),
        "charge_efficiency": st.floats(0.5, 1.0),
    }
)


@settings(max_examples=1)  # each example renders all ten pages (~15 s): the explicit one is the edge case
@given(inputs=_custom_inputs)
@example(inputs={"test_mass_kg": 300.0, "a_lbf": 0.01, "b_lbf_per_mph": 0.0, "c_lbf_per_mph2": 0.0, "city": 500.0})
def test_random_custom_vehicles_from_the_accepted_ranges_render_every_page(inputs):
    """Any custom vehicle the form or a link accepts renders on every page without an exception."""
    inputs = {**state.CUSTOM_DEFAULTS, **inputs}
    if inputs["energy_unit"] == "Wh/mi":  # the form's DC range is 20-2000 Wh/mi
        inputs["city"], inputs["highway"] = inputs["city"] * 4, inputs["highway"] * 4
    _vehicle, error = state.build_custom_vehicle(inputs)
    if error is not None:
        return  # outside the accepted ranges: the link's notice (tested above) is what every page shows
    for page in PAGES:
        at = _run(page, {"vehicle": "custom", "custom": state.custom_link_value(inputs)})
        assert not _crashes(at), (page, _crashes(at))
        assert at.session_state[state.VEHICLE] == state.CUSTOM_ID, page


# ---- JSON that could blow the stack, panel values of the wrong shape ----------------------------------------------


def test_a_link_of_deeply_nested_json_gives_a_notice_not_a_crash():
    at = _run("pages/0_Learn.py", {"vehicle": "custom", "custom": "[" * 3999})
    assert not _crashes(at)
    assert any("nests 3999 levels deep" in w.value for w in at.warning), [w.value for w in at.warning]


@pytest.mark.parametrize(
    "value",
    [
        {"seq": "x:2", "locks": 5},  # TypeError on c061ce6: the locks were iterated
        {"seq": "x:3", "locks": [["marginal_efficiency"]]},  # TypeError: a list is not hashable
        {"seq": [[[[[]]]]], "locks": []},
    ],
    ids=["locks-5", "nested-lock", "nested-seq"],
)
def test_a_panel_value_of_the_wrong_shape_is_refused_cleanly(value):
    at = _run(TUNE)
    before = dict(at.session_state[state.PARAMS])
    tuned = {name: before[name] for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction")}
    at.session_state[state.TUNE_WIDGET] = {"params": tuned, **value}
    at.run()
    assert not _crashes(at), _crashes(at)
    assert [e.value for e in at.error][0].startswith("Not applied:"), [e.value for e in at.error]
    assert dict(at.session_state[state.PARAMS]) == before
    at.run()  # the same value again (the browser keeps sending it): still refused, never compared in depth
    assert not _crashes(at), _crashes(at)


def test_a_panel_value_nested_50000_deep_is_read_without_walking_into_it():
    """AppTest deep-copies session state (it cannot carry this value), so the reader is checked directly:
    a 50,000-deep seq was stored and compared with the next one (RecursionError at the comparison)."""
    from ui import tune_component

    deep: list = []
    for _ in range(50_000):
        deep = [deep]
    assert not tune_component._valid_seq(deep)
    for value in (
        {"params": deep, "locks": []},
        {"params": {"marginal_efficiency": deep}},
        {"params": {}, "locks": deep},
    ):
        with pytest.raises(ValueError, match="the panel's"):
            tune_component._panel_value(value)


# ---- state that stays right -------------------------------------------------------------------------------------


def test_the_regen_limit_keeps_its_value_when_the_cutoff_changes():
    """/Tune?max_regen_kw=3000, then cutoff 6 mph in the popover: the limit became 1 kW (the box's clamp)."""
    at = _run(TUNE, {"max_regen_kw": "3000"})
    assert at.session_state[state.PARAMS]["max_regen_w"] == 3_000_000.0
    at.number_input(key="w_cutoff").set_value(6.0).run()
    assert not _crashes(at)
    assert at.session_state[state.PARAMS]["cutoff_mps"] == pytest.approx(6.0 * 0.44704)
    assert at.session_state[state.PARAMS]["max_regen_w"] == 3_000_000.0
    at.number_input(key="w_pmax").set_value(2500.0).run()  # the limit box still sets the limit
    assert at.session_state[state.PARAMS]["max_regen_w"] == 2_500_000.0


def test_negative_zero_from_a_link_is_shown_as_zero():
    at = _run("pages/0_Learn.py", {"offset_w": "-0", "rf": "-0"})
    sidebar = "\n".join(m.value for m in at.sidebar.markdown)
    assert "offset **0 W**" in sidebar and "RF **0.0 %**" in sidebar, sidebar
    assert "-0" not in sidebar, sidebar
