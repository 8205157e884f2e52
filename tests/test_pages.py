"""The dashboard's pages under Streamlit's AppTest: every page once for each kind of vehicle (a thesis
vehicle, an EPA catalogue vehicle, a custom vehicle), the Tune page's controls, links (URL query
parameters), the vehicle and cycle choices and uploads, parameter JSON files and the saved-tunings store.

What a page computes for each of the eight thesis vehicles is the core's job and is tested there
(tests/test_simulation.py, test_fitting.py); here each distinct path through a page runs once.

AppTest runs a page's script in this process, so the saved-tunings database is pointed at a
temporary folder for every test (``WILLANS_TUNINGS_DB``). A page file runs on its own
(``AppTest.from_file("pages/2_Tune.py")``) because each page calls ``ui.components.page()``; the
whole app (``app.py`` with ``st.navigation``) is used where a test moves between pages.
"""

from __future__ import annotations

import json
import math
import sqlite3
import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the pages import ui and willans_core from the repository root
    sys.path.insert(0, str(ROOT))

from ui import components, export, labels, state, tunings  # noqa: E402
from willans_core import (  # noqa: E402
    CycleDataError,
    ParameterError,
    PowertrainParams,
    catalogue_vehicles,
    cycle_from_csv,
    cycle_ids,
    load_vehicle,
    vehicle_ids,
)

TIMEOUT = 60

#: Every page of the app, from the menu the app draws (ui.components.NAVIGATION: file, label, icon), so
#: a page added to the menu is smoke-tested too; without that table, app.py and the files in pages/.
NAVIGATION = getattr(components, "NAVIGATION", None) or [("app.py", "Home", "")] + [
    (f"pages/{p.name}", p.stem.split("_", 1)[-1].replace("_", " "), "") for p in sorted((ROOT / "pages").glob("*.py"))
]
PAGE_FILES = [path for path, _label, _icon in NAVIGATION]
#: Titles (st.title) where they differ from the menu label.
TITLES = {"app.py": "Willans EV Lab", "pages/6_Report.py": "Report & export"}
PAGE_TITLES = {path: TITLES.get(path, label) for path, label, _icon in NAVIGATION}
SUB_PAGES = [p for p in PAGE_FILES if p != "app.py"]
TUNE = "pages/2_Tune.py"
VEHICLE_PAGE = "pages/1_Vehicle_and_cycle.py"
BMW = "bmw-i3-2017"
LEAF = "nissan-leaf-2016"
TESLA = "tesla-model-x-lr-2019"
#: An EPA catalogue vehicle that is not one of the thesis's eight (its preset is the catalogue default).
CATALOGUE = next(v.vehicle_id for v in catalogue_vehicles() if v.vehicle_id not in set(vehicle_ids()))

#: A small valid cycle file: accelerate to 30 mph, cruise, brake to a stop.
CYCLE_CSV = (
    "time_s,speed_mph\n" + "".join(f"{t},{min(t, 30) if t < 60 else max(0, 90 - t)}\n" for t in range(100))
).encode()


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    """The Tune page opens the saved-tunings store: never the user's own file."""
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


# ---- helpers ------------------------------------------------------------------------------------------------------


def app_test(script: str = "app.py", query: dict | None = None) -> AppTest:
    at = AppTest.from_file(str(ROOT / script), default_timeout=TIMEOUT)
    for key, value in (query or {}).items():
        at.query_params[key] = value
    return at


def run(script: str = "app.py", query: dict | None = None) -> AppTest:
    at = app_test(script, query)
    at.run()
    assert_clean(at)
    return at


def problems(at: AppTest) -> list[str]:
    """Uncaught exceptions and st.error messages on the page."""
    return [f"exception: {e.message}" for e in at.exception] + [f"st.error: {e.value}" for e in at.error]


def assert_clean(at: AppTest) -> None:
    found = problems(at)
    assert not found, "\n".join(found)


def warnings(at: AppTest) -> list[str]:
    return [w.value for w in at.warning]


def metric(at: AppTest, label: str) -> str:
    """A Tune readout as the in-browser panel shows it, from the page's state and the core's closed form."""
    return panel_readout(at)[label]


def pct(text: str) -> float:
    """'+0.17 %' -> 0.17."""
    return float(text.replace("%", "").strip())


def sidebar_text(at: AppTest) -> str:
    return "\n".join(m.value for m in at.sidebar.markdown) + "\n" + "\n".join(c.value for c in at.sidebar.caption)


def params(at: AppTest) -> dict:
    return dict(at.session_state[state.PARAMS])


def by_label(widgets, label: str):
    matches = [w for w in widgets if w.label == label]
    assert len(matches) == 1, f"widget {label!r} not found once in {[w.label for w in widgets]}"
    return matches[0]


DISPLAY_FACTOR = {"marginal_efficiency": 100.0, "offset_w": 1.0, "accessory_w": 1.0, "regen_fraction": 100.0}
_SEQ = {"n": 0}


def panel_args(at: AppTest) -> dict:
    """The arguments the page gave the Tune panel (ui/tune_component): parameters, locks, revision."""
    [element] = at.get("component_instance")
    args = json.loads(element.proto.json_args)
    for key in ("params", "locks"):  # sent as JSON text (ui/tune_component/__init__.py says why)
        args[key] = json.loads(args[key])
    return args


def panel_value(at: AppTest, name: str) -> float:
    """A tuned parameter in the panel's display unit (% or W), from the page's state."""
    return params(at)[name] * DISPLAY_FACTOR[name]


def set_panel(at: AppTest, locks: set | None = None, **display) -> AppTest:
    """What the browser panel sends when a slider, number box or lock changes (display units: % and W)."""
    current = params(at)
    sent = {name: current[name] for name in DISPLAY_FACTOR}
    sent.update({name: value / DISPLAY_FACTOR[name] for name, value in display.items()})
    _SEQ["n"] += 1
    at.session_state[state.TUNE_WIDGET] = {
        "seq": f"test:{_SEQ['n']}",
        "params": sent,
        "locks": sorted(at.session_state[state.LOCKS] if locks is None else locks),
    }
    return at.run()


def panel_readout(at: AppTest) -> dict:
    """Residuals and ME_net as the panel computes them (the core's closed form on the page's state)."""
    from willans_core import load_cycle
    from willans_core.closed_form import evaluate, tune_sums
    from willans_core.netline import CITY_HIGHWAY

    p = params(at)
    vehicle = state_vehicle(at)
    sums = tune_sums(
        vehicle, [load_cycle(c) for c in CITY_HIGHWAY], cutoff_mps=p["cutoff_mps"], max_regen_w=p["max_regen_w"]
    )
    ev = evaluate(sums, p)
    return {
        "City residual": labels.signed_pct(ev["residual_pct"]["udds"]),
        "Highway residual": labels.signed_pct(ev["residual_pct"]["hwfet"]),
        "EPA ME_net": f"{100 / ev['epa_line']['slope']:.2f} %",
        "EPA offset": f"offset {ev['epa_line']['offset_net_kw']:.3f} kW",
        "model ME_net": f"{100 / ev['model_line']['slope']:.2f} %",
        "model offset": f"offset {ev['model_line']['offset_net_kw']:.3f} kW",
    }


def state_vehicle(at: AppTest):
    vid = at.session_state[state.VEHICLE]
    if vid == state.CUSTOM_ID:
        vehicle, _error = state.build_custom_vehicle(at.session_state[state.CUSTOM])
        return vehicle
    if state.is_catalogue(vid):
        from willans_core.catalogue import catalogue_vehicle

        return catalogue_vehicle(vid, charge_efficiency=at.session_state[state.CHARGE])
    return load_vehicle(vid)


def tune_readout(at: AppTest) -> dict:
    r = panel_readout(at)
    return {
        "city": r["City residual"],
        "highway": r["Highway residual"],
        "epa": (r["EPA ME_net"], r["EPA offset"]),
        "model": (r["model ME_net"], r["model offset"]),
        "sidebar": sidebar_text(at),
    }


def preset(vehicle_id: str) -> dict:
    return load_vehicle(vehicle_id).preset.as_dict()


def pp(**changes) -> PowertrainParams:
    """A parameter set: the BMW's thesis values with ``changes``."""
    return PowertrainParams(**{**preset(BMW), **changes})


# ---- smoke: every page once for each kind of vehicle ---------------------------------------------------------------
# A thesis vehicle and a catalogue vehicle come from the link; the custom vehicle is entered on the Vehicle & cycle
# page and then visits every page (test_a_valid_custom_vehicle_is_used_on_every_page).


@pytest.mark.parametrize("vehicle_id", [BMW, CATALOGUE], ids=["thesis", "catalogue"])
@pytest.mark.parametrize("script", PAGE_FILES)
def test_every_page_runs_for_each_kind_of_vehicle(script, vehicle_id):
    at = run(script, {"vehicle": vehicle_id})
    assert [t.value for t in at.title][:1] == [PAGE_TITLES[script]]
    assert not [w for w in warnings(at) if "link" in w], "a valid vehicle id in the link gave a notice"
    assert load_vehicle(vehicle_id).name in sidebar_text(at)
    assert at.session_state[state.VEHICLE] == vehicle_id


def test_the_vehicle_page_runs_for_every_built_in_cycle():
    # One session visits every built-in cycle (the cycle statistics and speed trace are drawn for each); whole
    # US06 and its City/Highway parts are the cycles with uncounted steps.
    at = run(VEHICLE_PAGE)
    for cycle_id in cycle_ids():
        at.selectbox(key="w_cycle").set_value(cycle_id).run()
        assert_clean(at)
        assert at.session_state[state.CYCLE] == cycle_id
        assert not warnings(at), cycle_id


@pytest.mark.parametrize("script", [TUNE, "pages/3_Plots.py"])
def test_tune_and_plots_run_on_a_part_of_a_cycle(script):
    # US06 City is bags 1 + 3 of one US06 run: the traces have steps that do not count.
    at = run(script, {"cycle": "us06-city", "vehicle": TESLA})
    assert at.session_state[state.CYCLE] == "us06-city"
    assert not warnings(at)


def test_the_learn_page_willans_line_sliders_redraw_without_errors():
    at = run("pages/0_Learn.py")
    at.slider(key="learn_slope").set_value(3.0).run()
    assert_clean(at)
    assert "33.3 %" in " ".join(c.value for c in at.caption)


def test_a_vehicle_chosen_on_one_page_is_the_vehicle_on_every_page():
    at = run()
    at.switch_page(VEHICLE_PAGE).run()
    at.selectbox(key="w_vehicle").set_value("tesla-model-x-lr-2019").run()
    assert_clean(at)
    for script in SUB_PAGES:
        at.switch_page(script).run()
        assert_clean(at)
        assert "2019 Tesla Model X Long Range" in sidebar_text(at), script
        assert at.query_params["vehicle"] == "tesla-model-x-lr-2019"


# ---- Tune page ----------------------------------------------------------------------------------------------------


def test_moving_the_me_slider_changes_the_model_not_the_epa_line():
    at = run(TUNE)
    before = tune_readout(at)
    assert "ME **92.00 %**" in before["sidebar"]

    set_panel(at, marginal_efficiency=95.0)
    assert_clean(at)
    after = tune_readout(at)
    assert params(at)["marginal_efficiency"] == pytest.approx(0.95)
    assert "ME **95.00 %**" in after["sidebar"]
    assert after["model"] != before["model"]
    assert after["city"] != before["city"] and after["highway"] != before["highway"]
    assert after["epa"] == before["epa"], "the EPA line comes from EPA data alone"
    assert panel_value(at, "marginal_efficiency") == pytest.approx(95.0)
    assert at.query_params["me"] == "0.95"


@pytest.mark.parametrize(
    ("name", "typed", "si", "shown"),
    [
        ("marginal_efficiency", 93.37, 0.9337, "ME **93.37 %**"),
        ("offset_w", 200.0, 200.0, "offset **200 W**"),
        ("accessory_w", 512.0, 512.0, "accessory **512 W**"),
        ("regen_fraction", 80.5, 0.805, "RF **80.5 %**"),
    ],
)
def test_the_exact_number_input_sets_the_parameter(name, typed, si, shown):
    at = run(TUNE)
    epa = tune_readout(at)["epa"]
    set_panel(at, **{name: typed})
    assert_clean(at)
    assert params(at)[name] == pytest.approx(si)
    assert shown in sidebar_text(at)
    # The panel is sent nothing new: it shows the value it sent (its arguments stay, so no bytes are re-sent).
    assert panel_value(at, name) == pytest.approx(typed)
    assert tune_readout(at)["epa"] == epa


@pytest.mark.parametrize("vehicle_id", [LEAF, CATALOGUE], ids=["thesis", "catalogue"])
def test_autofit_matches_both_epa_points(vehicle_id):
    # Auto-fit on each vehicle is the core's (tests/test_fitting.py); the page once per kind of vehicle.
    at = run(TUNE, {"vehicle": vehicle_id})
    # Start away from the preset so the fit has something to do.
    set_panel(at, marginal_efficiency=85.0)
    before = tune_readout(at)
    at.button(key="w_autofit").click().run()
    assert_clean(at)
    after = tune_readout(at)
    assert abs(pct(after["city"])) < 0.1, after
    assert abs(pct(after["highway"])) < 0.1, after
    assert after["epa"] == before["epa"], "Auto-fit must not move the EPA line"
    assert after["model"][0] == after["epa"][0], "the fitted model line has EPA's ME_net"
    message = [m.value for m in at.success] + [w for w in warnings(at) if w.startswith("Auto-fit")]
    assert len(message) == 1 and message[0].startswith("Auto-fit:")


def test_autofit_on_the_bmw_gives_zero_residuals_and_a_success_message():
    at = run(TUNE, {"vehicle": BMW})
    epa = tune_readout(at)["epa"]
    at.button(key="w_autofit").click().run()
    assert_clean(at)
    readout = tune_readout(at)
    assert readout["city"] in ("+0.00 %", "-0.00 %") and readout["highway"] in ("+0.00 %", "-0.00 %")
    assert readout["epa"] == epa
    assert [m.value for m in at.success][0].startswith("Auto-fit: exact fit inside the plausible ranges")
    # The panel is sent the fitted values exactly (a change made on the server: a new revision).
    p = params(at)
    assert panel_args(at)["params"]["accessory_w"] == pytest.approx(p["accessory_w"], abs=1e-9)
    assert f"accessory **{p['accessory_w']:.0f} W**" in readout["sidebar"]


def test_a_locked_parameter_keeps_its_value_through_autofit():
    at = run(TUNE)
    set_panel(at, offset_w=300.0)
    set_panel(at, locks={"offset_w"})
    assert_clean(at)
    assert "Locked: offset" in sidebar_text(at)
    other_before = {k: v for k, v in params(at).items() if k != "offset_w"}

    at.button(key="w_autofit").click().run()
    assert_clean(at)
    p = params(at)
    assert p["offset_w"] == 300.0
    assert panel_value(at, "offset_w") == 300.0
    assert panel_args(at)["locks"] == ["offset_w"]
    assert {k: v for k, v in p.items() if k != "offset_w"} != other_before, "the free parameters were fitted"
    assert abs(pct(metric(at, "City residual"))) < 0.1 and abs(pct(metric(at, "Highway residual"))) < 0.1

    set_panel(at, locks=set())
    assert "Locked" not in sidebar_text(at)
    assert state.LOCKS in at.session_state and not at.session_state[state.LOCKS]


def test_locking_every_parameter_leaves_autofit_nothing_to_change():
    at = run(TUNE)
    set_panel(at, locks={"marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"})
    before = params(at)
    at.button(key="w_autofit").click().run()
    assert not at.exception
    assert {k: params(at)[k] for k in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction")} == {
        k: before[k] for k in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction")
    }


def test_reset_restores_the_thesis_preset():
    at = run(TUNE, {"vehicle": LEAF})
    start = tune_readout(at)
    set_panel(at, marginal_efficiency=88.0)
    set_panel(at, accessory_w=1000.0)
    at.button(key="w_autofit").click().run()
    assert params(at) != preset(LEAF)

    at.button(key="w_reset").click().run()
    assert_clean(at)
    assert params(at) == preset(LEAF)
    assert tune_readout(at) == start
    assert panel_value(at, "marginal_efficiency") == pytest.approx(97.0)
    assert panel_value(at, "accessory_w") == pytest.approx(585.0)
    assert any("reset to the thesis values" in i.value for i in at.info)


def test_advanced_no_regen_limit_and_cutoff():
    at = run(TUNE)
    at.checkbox(key="w_nolimit").check().run()
    assert_clean(at)
    assert math.isinf(params(at)["max_regen_w"])
    assert "regen limit none" in sidebar_text(at)
    at.number_input(key="w_cutoff").set_value(10.0).run()
    assert "cutoff 10.0 mph" in sidebar_text(at)
    assert at.query_params["cutoff_mph"] == "10"
    assert math.isinf(params(at)["max_regen_w"]), "changing the cutoff keeps 'no limit'"


def test_a_link_keeps_no_regen_power_limit():
    """Found by this suite: sync_url() left max_regen_kw out for an infinite limit (fixed in d150f52)."""
    at = run(TUNE)
    at.checkbox(key="w_nolimit").check().run()
    link = dict(at.query_params)
    assert link["max_regen_kw"] == state.NO_LIMIT
    opened = run(TUNE, link)
    assert not warnings(opened)
    assert math.isinf(params(opened)["max_regen_w"])
    assert "regen limit none" in sidebar_text(opened)


def test_parameter_json_upload_on_the_tune_page():
    at = run(TUNE)
    data = json.dumps({"marginal_efficiency": 0.9, "offset_w": 222, "colour": "red"}).encode()
    at.file_uploader(key="w_params_upload").set_value(("p.json", data, "application/json")).run()
    assert_clean(at)
    captions = " ".join(c.value for c in at.caption)
    assert "ignored unknown keys: colour" in captions and "kept current values for" in captions
    assert params(at)["marginal_efficiency"] == 0.92, "nothing changes before Apply"
    at.button(key="w_apply_json").click().run()
    assert params(at)["marginal_efficiency"] == 0.9 and params(at)["offset_w"] == 222.0
    assert "ME **90.00 %**" in sidebar_text(at)

    at.file_uploader(key="w_params_upload").set_value(("p.json", b'{"marginal_efficiency": 92}', "text/json")).run()
    assert not at.exception
    assert ["fractions, not percent" in e.value for e in at.error] == [True]
    assert params(at)["marginal_efficiency"] == 0.9


def test_saved_tunings_on_the_tune_page(tmp_path):
    at = run(TUNE)
    set_panel(at, offset_w=321.0)
    at.text_input(key="w_tuning_name").input("first").run()
    at.button(key="w_tuning_save").click().run()
    assert_clean(at)
    assert [s.value for s in at.success] == ["Saved 'first'."]
    loads = [b for b in at.button if b.key and b.key.startswith("w_tload_")]
    assert len(loads) == 1

    at.button(key="w_reset").click().run()
    assert params(at)["offset_w"] == 143.0
    loads[0].click().run()
    assert params(at)["offset_w"] == 321.0

    at.text_input(key="w_tuning_name").input("   ").run()
    at.button(key="w_tuning_save").click().run()
    assert [e.value for e in at.error] == ["give the tuning a name"]

    [b for b in at.button if b.key and b.key.startswith("w_tdel_")][0].click().run()
    assert not [b for b in at.button if b.key and b.key.startswith("w_tload_")]
    assert (tmp_path / "tunings.sqlite").exists()


# ---- links: URL query parameters ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("query", "key", "fallback"),
    [
        ({"me": "abc"}, "me", ("marginal_efficiency", 0.92)),
        ({"me": "nan"}, "me", ("marginal_efficiency", 0.92)),
        ({"me": "92"}, "me", ("marginal_efficiency", 0.92)),
        ({"vehicle": "../../etc"}, "vehicle", ("vehicle", BMW)),
        ({"vehicle": "<script>alert(1)</script>"}, "vehicle", ("vehicle", BMW)),
        ({"cycle": "nope"}, "cycle", ("cycle", "udds")),
        ({"rf": "5"}, "rf", ("regen_fraction", 0.94)),
        ({"offset_w": "-1"}, "offset_w", ("offset_w", 143.0)),
        ({"max_regen_kw": "0"}, "max_regen_kw", ("max_regen_w", 125000.0)),
    ],
)
def test_a_bad_link_value_gives_a_notice_and_the_default(query, key, fallback):
    at = run(TUNE, query)
    notices = warnings(at)
    assert len(notices) == 1, notices
    assert f"link's {key}" in notices[0]
    name, value = fallback
    if name == "vehicle":
        assert at.session_state[state.VEHICLE] == value
    elif name == "cycle":
        assert at.session_state[state.CYCLE] == value
    else:
        assert params(at)[name] == value
    # The URL is rewritten to the valid state, and the notice shows once.
    assert at.query_params.get(key) != query[key]
    at.run()
    assert_clean(at)
    assert not warnings(at)


@pytest.mark.parametrize("script", PAGE_FILES)
def test_several_bad_link_values_each_get_a_notice(script):
    # Every page reads the link (the home page too, where a shared link usually lands); the browser's hostile-link
    # check (tests/test_security_browser.py) relies on this and opens a few of them.
    at = run(script, {"me": "abc", "vehicle": "../../etc", "cycle": "nope", "rf": "5"})
    notices = " ".join(warnings(at))
    for key in ("me", "vehicle", "cycle", "rf"):
        assert f"link's {key}" in notices
    assert at.session_state[state.VEHICLE] == BMW and at.session_state[state.CYCLE] == "udds"
    assert params(at) == preset(BMW)


def test_a_long_bad_link_value_is_shortened_in_the_notice():
    at = run(TUNE, {"vehicle": "x" * 5000})
    [notice] = warnings(at)
    assert len(notice) < 1000


@pytest.mark.parametrize("script", ["app.py", TUNE])
def test_a_valid_link_sets_vehicle_cycle_and_parameters(script):
    at = run(script, {"vehicle": LEAF, "cycle": "hwfet", "me": "0.95"})
    assert not warnings(at)
    assert at.session_state[state.VEHICLE] == LEAF
    assert at.session_state[state.CYCLE] == "hwfet"
    assert params(at) == {**preset(LEAF), "marginal_efficiency": 0.95}
    text = sidebar_text(at)
    assert "2016 Nissan Leaf" in text and "HWFET" in text and "ME **95.00 %**" in text
    if script == TUNE:
        assert panel_value(at, "marginal_efficiency") == pytest.approx(95.0)
        assert panel_value(at, "accessory_w") == pytest.approx(585.0)


def test_the_url_reproduces_a_tuned_view():
    at = run(TUNE, {"vehicle": "jaguar-i-pace-2019"})
    at.button(key="w_autofit").click().run()
    link = dict(at.query_params)
    tuned = params(at)
    opened = run(TUNE, link)
    assert not warnings(opened)
    for name, value in tuned.items():
        assert params(opened)[name] == pytest.approx(value, rel=1e-5), name
    for label in ("City residual", "Highway residual"):
        assert abs(pct(metric(opened, label))) < 0.01, "the link's 6 significant figures keep the fit"


# ---- Vehicle & cycle page -----------------------------------------------------------------------------------------


def test_picking_another_vehicle_resets_the_parameters_to_its_preset():
    at = run()
    at.switch_page(TUNE).run()
    set_panel(at, marginal_efficiency=80.0)
    at.button(key="w_autofit").click().run()
    at.switch_page(VEHICLE_PAGE).run()
    assert at.selectbox(key="w_vehicle").value == BMW
    at.selectbox(key="w_vehicle").set_value(LEAF).run()
    assert_clean(at)
    assert at.session_state[state.VEHICLE] == LEAF
    assert params(at) == preset(LEAF)
    assert "2016 Nissan Leaf" in sidebar_text(at)
    assert at.subheader[2].value == "2016 Nissan Leaf"

    at.switch_page(TUNE).run()
    assert_clean(at)
    assert panel_value(at, "marginal_efficiency") == pytest.approx(97.0)
    assert not at.success, "the old vehicle's Auto-fit message is gone"


def test_picking_a_cycle_sets_it_everywhere():
    at = run()
    at.switch_page(VEHICLE_PAGE).run()
    at.selectbox(key="w_cycle").set_value("us06").run()
    assert_clean(at)
    assert at.session_state[state.CYCLE] == "us06"
    at.switch_page("pages/3_Plots.py").run()
    assert "US06" in sidebar_text(at)
    assert at.query_params["cycle"] == "us06"


def _custom_form(at: AppTest) -> dict:
    return {w.label: w.value for w in [*at.number_input, *at.text_input, *at.radio]}


def test_a_custom_vehicle_with_invalid_input_shows_an_error_and_keeps_what_was_typed():
    at = run(VEHICLE_PAGE)
    by_label(at.text_input, "name").input("Typed EV")
    by_label(at.number_input, "A [lbf]").set_value(45.5)
    by_label(at.number_input, "City (UDDS) [MPGe]").set_value(0.0)  # below the 10 MPGe limit
    at.button[0].click().run()  # "Use this vehicle"
    assert not at.exception
    [field, error] = [e.value.replace("\\", "") for e in at.error]  # the markdown source: escapes out
    assert field == "City (UDDS) [MPGe]: 0 MPGe is out of range: allowed from 10 to 500 MPGe."
    assert error.startswith("Custom vehicle not used: 1 value(s) out of range, marked above")
    assert at.session_state[state.VEHICLE] == BMW, "the invalid vehicle is not used"

    for _ in range(2):  # what was typed survives the error and the next rerun
        form = _custom_form(at)
        assert form["name"] == "Typed EV"
        assert form["A [lbf]"] == 45.5
        assert form["City (UDDS) [MPGe]"] == 0.0
        at.run()
    assert at.session_state["w_custom_a_lbf"] == 45.5
    assert at.session_state[state.CUSTOM] == state.CUSTOM_DEFAULTS, "invalid inputs are never put in use"


def test_a_custom_vehicle_from_energies_that_exceed_100_percent_is_refused():
    at = run(VEHICLE_PAGE)
    by_label(at.radio, "charging efficiency from").set_value("energies")
    by_label(at.number_input, "usable battery [kWh]").set_value(80.0)
    by_label(at.number_input, "AC recharge [kWh]").set_value(60.0)
    at.button[0].click().run()
    assert not at.exception
    assert ["above 100 %" in e.value for e in at.error] == [True]
    assert at.session_state[state.VEHICLE] == BMW


def test_correcting_an_invalid_custom_vehicle_needs_one_submit():
    """Found by this suite: keyless form widgets dropped the first correction after an error (fixed in d150f52)."""
    at = run(VEHICLE_PAGE)
    by_label(at.number_input, "City (UDDS) [MPGe]").set_value(0.0)
    at.button[0].click().run()
    assert at.error
    by_label(at.number_input, "City (UDDS) [MPGe]").set_value(140.0)
    at.button[0].click().run()
    assert not at.error, [e.value for e in at.error]
    assert at.session_state[state.VEHICLE] == state.CUSTOM_ID


def test_a_valid_custom_vehicle_is_used_on_every_page():
    at = run()
    at.switch_page(VEHICLE_PAGE).run()
    by_label(at.text_input, "name").input("Lab EV")
    by_label(at.number_input, "test mass (EPA ETW) [kg]").set_value(2100.0)
    at.button[0].click().run()
    assert_clean(at)
    assert at.session_state[state.VEHICLE] == state.CUSTOM_ID
    assert at.selectbox(key="w_vehicle").value == state.CUSTOM_ID
    for script in SUB_PAGES:
        at.switch_page(script).run()
        assert_clean(at)
        assert "Lab EV" in sidebar_text(at), script
    at.switch_page(TUNE).run()
    at.button(key="w_autofit").click().run()
    assert_clean(at)
    # 2100 kg with the default EPA results cannot be matched inside the hard limits: the page says so.
    worst = max(abs(pct(metric(at, "City residual"))), abs(pct(metric(at, "Highway residual"))))
    [message] = [w for w in warnings(at) if w.startswith("Auto-fit")]
    assert worst >= 0.1 and "no exact fit" in message and f"{worst:.2f} %" in message


def test_an_uploaded_cycle_is_used_on_every_page():
    at = run()
    at.switch_page(VEHICLE_PAGE).run()
    at.file_uploader(key="w_upload").set_value(("my trip.csv", CYCLE_CSV, "text/csv")).run()
    assert_clean(at)
    assert at.session_state[state.CYCLE] == state.UPLOAD_ID
    assert at.selectbox(key="w_cycle").value == state.UPLOAD_ID
    assert "my trip.csv" in sidebar_text(at)
    for script in SUB_PAGES:
        at.switch_page(script).run()
        assert_clean(at)
        assert "my trip.csv" in sidebar_text(at), script
    # Back to a built-in cycle.
    at.switch_page(VEHICLE_PAGE).run()
    at.selectbox(key="w_cycle").set_value("hwfet").run()
    assert at.session_state[state.CYCLE] == "hwfet"


@pytest.mark.parametrize(
    "data",
    [b"garbage\x00\xff\xfe", b"", b"time_s,speed_mph\n0,abc\n1,def\n", b"a,b\n1,2\n"],
    ids=["binary", "empty", "not-numbers", "no-units"],
)
def test_a_bad_cycle_upload_gives_an_error_and_keeps_the_cycle(data):
    at = run(VEHICLE_PAGE, {"cycle": "hwfet"})
    at.file_uploader(key="w_upload").set_value(("bad.csv", data, "text/csv")).run()
    assert not at.exception
    [error] = [e.value for e in at.error]
    assert error.startswith("This file was not loaded:") and "bad.csv" in error
    assert at.session_state[state.CYCLE] == "hwfet"


def test_an_uploaded_cycle_on_the_validate_page_adds_a_prediction():
    at = run("pages/4_Validate.py")
    at.file_uploader(key="w_validate_upload").set_value(("extra.csv", CYCLE_CSV, "text/csv")).run()
    assert_clean(at)
    assert any("extra.csv" in str(df.value.to_dict()) for df in at.dataframe)


@pytest.mark.parametrize(
    ("text", "distance_mi"),
    [
        ("time_s,speed_mph\n0,0\n1,10\n2,20\n3,0\n", 30 / 3600),
        ("Time (s);Speed (km/h)\n0;0\n1;36\n2;36\n3;0\n", 72 / 3600 / 1.609344),
        ("time,speed_mps\n0,0\n1,10\n2,0\n", 10 / 1609.344),
    ],
    ids=["mph", "kmh-semicolon", "mps"],
)
def test_cycle_from_csv_reads_the_units_an_upload_names(text, distance_mi):
    cycle = cycle_from_csv(text.encode(), name="upload.csv")
    assert cycle.stats.distance_mi == pytest.approx(distance_mi, rel=0.02)


def test_cycle_from_csv_names_the_file_in_its_errors():
    with pytest.raises(CycleDataError, match="trip.csv"):
        cycle_from_csv(b"time_s,speed_mph\n0,1\n0,2\n", name="trip.csv")


def test_state_falls_back_to_a_built_in_cycle_when_the_stored_upload_is_unreadable():
    at = run(VEHICLE_PAGE)
    at.session_state[state.UPLOAD] = ("gone.csv", b"\x00\x01")
    at.session_state[state.CYCLE] = state.UPLOAD_ID
    at.run()
    assert_clean(at)
    assert at.session_state[state.CYCLE] == state.DEFAULT_CYCLE


# ---- parameter JSON -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("vehicle_id", vehicle_ids())
def test_params_json_round_trip(vehicle_id):
    p = load_vehicle(vehicle_id).preset
    text = export.params_json(p, vehicle_id)
    loaded, notes = export.params_from_json(text, pp())
    assert loaded == p
    assert notes == [f"file was saved for vehicle {vehicle_id!r}"]
    loaded_bytes, _ = export.params_from_json(text.encode("utf-8"), pp())
    assert loaded_bytes == p


def test_params_json_round_trip_without_a_regen_limit():
    p = pp(marginal_efficiency=0.9, offset_w=100.0, max_regen_w=math.inf)
    text = export.params_json(p, BMW)
    assert json.loads(text)["max_regen_kw"] is None
    loaded, _ = export.params_from_json(text, load_vehicle(BMW).preset)
    assert loaded == p


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"{not json", "not valid JSON"),
        (b"", "not valid JSON"),
        (b"[0.9, 100]", "expected a JSON object"),
        (b'"0.9"', "expected a JSON object"),
        (b"\xff\xfe\x00garbage", "not UTF-8"),
        (b'{"marginal_efficiency": 92}', "fractions, not percent"),
        (b'{"regen_fraction": 94}', "fractions, not percent"),
        (b'{"marginal_efficiency": "0.9"}', "must be a finite number"),
        (b'{"marginal_efficiency": true}', "must be a finite number"),
        (b'{"marginal_efficiency": NaN}', "must be a finite number"),
        (b'{"offset_w": Infinity}', "must be a finite number"),
        (b'{"offset_w": -5}', "out of range"),
        (b'{"max_regen_kw": 0}', "must be positive"),
        (b" " * 30_000, "at most"),
    ],
)
def test_malformed_params_json_raises_parameter_error(data, match):
    with pytest.raises(ParameterError, match=match):
        export.params_from_json(data, pp())


def test_params_json_extra_and_missing_keys_give_notes_and_keep_the_base():
    base = load_vehicle(LEAF).preset
    loaded, notes = export.params_from_json('{"offset_w": 250, "zeta": 1, "alpha": 2}', base)
    assert loaded == PowertrainParams(**{**base.as_dict(), "offset_w": 250.0})
    assert "ignored unknown keys: alpha, zeta" in notes
    assert any(n.startswith("kept current values for: marginal_efficiency") for n in notes)


def test_params_json_with_a_bom_and_units_converts_cutoff_and_limit():
    text = "\ufeff" + json.dumps({"cutoff_mph": 10, "max_regen_kw": 50})
    loaded, _ = export.params_from_json(text.encode("utf-8"), pp())
    assert loaded.cutoff_mph == pytest.approx(10.0)
    assert loaded.max_regen_w == 50_000.0


# ---- saved tunings ------------------------------------------------------------------------------------------------


def test_tuning_store_save_list_load_delete(tmp_path):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    assert store.notice is None
    assert store.list(BMW) == []
    a = pp(marginal_efficiency=0.9, offset_w=100.0, accessory_w=300.0, regen_fraction=0.9)
    b = pp(marginal_efficiency=0.95, offset_w=200.0, accessory_w=400.0, max_regen_w=math.inf)
    store.save(BMW, "a", a)
    store.save(BMW, "  b  ", b)
    store.save(LEAF, "a", b)
    saved = store.list(BMW)
    assert [t.name for t in saved] == ["b", "a"]  # newest first, name stripped
    assert {t.name: t.params for t in saved} == {"a": a, "b": b}
    assert [t.params for t in store.list(LEAF)] == [b]
    # A second store on the same file sees the same rows.
    assert [t.name for t in tunings.TuningStore(tmp_path / "t.sqlite").list(BMW)] == ["b", "a"]
    store.delete(saved[0].id)
    assert [t.name for t in store.list(BMW)] == ["a"]
    assert [t.name for t in store.list(LEAF)] == ["a"]


def test_saving_under_an_existing_name_overwrites_only_when_asked(tmp_path):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    store.save(BMW, "mine", pp(offset_w=100.0))
    with pytest.raises(tunings.NameTakenError):
        store.save(BMW, "mine", pp(offset_w=250.0))
    assert store.list(BMW)[0].params.offset_w == 100.0
    store.save(BMW, "mine", pp(offset_w=250.0), overwrite=True)
    saved = store.list(BMW)
    assert len(saved) == 1
    assert saved[0].params.offset_w == 250.0


@pytest.mark.parametrize("name", ["", "   ", "x" * (tunings.MAX_NAME_LENGTH + 1)])
def test_bad_tuning_names_are_refused(tmp_path, name):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    with pytest.raises(ParameterError):
        store.save(BMW, name, pp())
    assert store.list(BMW) == []


def test_tuning_store_uses_the_environment_path(tmp_path, monkeypatch):
    path = tmp_path / "sub" / "dir" / "env.sqlite"
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(path))
    store = tunings.TuningStore()
    assert store.path == path and path.exists()


def test_a_corrupt_tunings_file_is_moved_aside_with_a_notice(tmp_path, caplog):
    path = tmp_path / "t.sqlite"
    garbage = b"this is not a database\x00\xff" * 200
    path.write_bytes(garbage)
    with caplog.at_level("WARNING", logger="willans_ev_lab"):
        store = tunings.TuningStore(path)
    assert store.notice and "moved aside" in store.notice and "new, empty one" in store.notice
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("t.sqlite.corrupt-")]
    assert len(aside) == 1 and aside[0].read_bytes() == garbage, "the corrupt file is kept, not deleted"
    assert str(tmp_path) not in store.notice, "the page never shows a server path"
    assert str(aside[0]) in caplog.text, "the operator's log names the moved file"
    # The fresh database works.
    store.save(BMW, "after", pp(offset_w=111.0))
    assert [t.params.offset_w for t in store.list(BMW)] == [111.0]
    assert tunings.TuningStore(path).notice is None


def test_a_corrupt_tunings_file_notice_shows_on_the_tune_page(tmp_path):
    (tmp_path / "tunings.sqlite").write_bytes(b"\x00garbage" * 100)
    at = run(TUNE)
    assert any("could not be read" in w for w in warnings(at))
    at.run()
    assert not any("could not be read" in w for w in warnings(at)), "the fresh file opens cleanly"


@pytest.mark.parametrize(
    "name",
    [
        "Robert'); DROP TABLE tunings;--",
        'he said "hi"',
        "it's mine",
        "%",
        "_",
        "a' OR '1'='1",
        "名前 🚗",
        "back\\slash",
    ],
)
def test_tuning_names_are_stored_literally(tmp_path, name):
    path = tmp_path / "t.sqlite"
    store = tunings.TuningStore(path)
    store.save(BMW, "other", pp(offset_w=1.0))
    store.save(BMW, name, pp(offset_w=2.0))
    by_name = {t.name: t.params.offset_w for t in store.list(BMW)}
    assert by_name == {"other": 1.0, name: 2.0}
    with sqlite3.connect(path) as con:
        assert con.execute("SELECT COUNT(*) FROM tunings").fetchone()[0] == 2
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
    assert "tunings" in tables
    assert store.list(name) == [], "a vehicle id is matched literally too"


def test_an_unreadable_row_is_skipped(tmp_path):
    path = tmp_path / "t.sqlite"
    store = tunings.TuningStore(path)
    store.save(BMW, "good", pp())
    with sqlite3.connect(path) as con:
        con.execute(
            "INSERT INTO tunings (vehicle_id, name, params_json, created_at) VALUES (?, ?, ?, ?)",
            (BMW, "bad", '{"marginal_efficiency": 7}', 0.0),
        )
    assert [t.name for t in store.list(BMW)] == ["good"]


def test_an_autofit_message_goes_when_the_parameters_change():
    at = run(TUNE)
    at.button(key="w_autofit").click().run()
    assert [m.value for m in at.success][0].startswith("Auto-fit:")
    set_panel(at, marginal_efficiency=85.0)
    assert_clean(at)
    assert not [m.value for m in at.success if m.value.startswith("Auto-fit:")]


def test_autofit_with_every_parameter_locked_says_so():
    at = run(TUNE)
    set_panel(at, locks={"marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"})
    before = params(at)
    at.button(key="w_autofit").click().run()
    assert_clean(at)
    assert any("All four parameters are locked" in m.value for m in at.info)
    assert params(at) == before


def test_a_link_made_with_an_uploaded_cycle_says_links_cannot_carry_it():
    at = run(TUNE, {"cycle": "upload"})
    assert_clean(at)
    assert any("uploaded cycle" in w for w in warnings(at))
    assert at.session_state[state.CYCLE] == "udds"


# ---- the in-browser Tune panel and what the server does with its value -------------------------------------------


def test_a_panel_value_is_applied_once_and_its_arguments_stay():
    """After a move made in the browser the panel's arguments stay (Streamlit then re-sends no bytes of them)."""
    at = run(TUNE)
    first = panel_args(at)
    set_panel(at, marginal_efficiency=91.9)
    assert_clean(at)
    assert params(at)["marginal_efficiency"] == pytest.approx(0.919)
    assert at.query_params["me"] == "0.919"
    assert "ME **91.90 %**" in sidebar_text(at)
    assert panel_args(at) == first, "the panel shows the value it sent: nothing new to send it"
    at.run()  # an unrelated rerun keeps it too
    assert panel_args(at) == first
    at.button(key="w_autofit").click().run()  # a change made on the server is sent, with a new revision
    args = panel_args(at)
    assert args["rev"] == first["rev"] + 1
    assert args["params"]["marginal_efficiency"] == pytest.approx(params(at)["marginal_efficiency"])


def test_a_panel_value_out_of_range_is_refused_and_the_state_sent_back():
    at = run(TUNE)
    first = panel_args(at)
    set_panel(at, marginal_efficiency=140.0)
    assert [e.value for e in at.error][0].startswith("Not applied: marginal_efficiency = 1.4")
    assert params(at)["marginal_efficiency"] == 0.92
    sent = panel_args(at)
    assert sent["rev"] > first["rev"], "a new revision: the panel shows the server's parameters again"
    assert sent["params"]["marginal_efficiency"] == 0.92


def test_no_regen_power_limit_off_again_restores_the_limit_it_replaced():
    """The limit it replaced comes back: toggling 'no regen power limit' on and off replaced the Model X's 398 kW with 100."""
    at = run(TUNE, {"vehicle": "tesla-model-x-lr-2019"})
    assert params(at)["max_regen_w"] == 398_000.0
    at.checkbox(key="w_nolimit").check().run()
    assert math.isinf(params(at)["max_regen_w"])
    assert at.number_input(key="w_pmax").value == 398.0, "the disabled box shows the limit that comes back"
    at.checkbox(key="w_nolimit").uncheck().run()
    assert_clean(at)
    assert params(at)["max_regen_w"] == 398_000.0


def test_tune_number_inputs_show_the_precision_they_step():
    """A box shows what it steps: a box stepping finer than it shows changes invisibly."""
    at = run(TUNE)
    for key in ("w_cutoff", "w_pmax"):
        box = at.number_input(key=key)
        decimals = len(box.format.split(".")[1].rstrip("f")) if "." in box.format else 0
        assert box.step >= 10.0**-decimals, (key, box.step, box.format)
    from ui.tune_component import CONTROLS

    for name, spec in CONTROLS.items():
        assert spec["input_step"] >= 10.0 ** -spec["decimals"] - 1e-12, name
