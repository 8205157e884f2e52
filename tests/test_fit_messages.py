"""Auto-fit's messages are built from the fit's records (BoundHit, the residuals) and the parameter registry's
display format (ui/fit_messages.py), never by rewriting the core's English text.

The page once said "Residuals: City +0 % %, Highway +0 % %" (Model X), named parameters by their code names in
the "Opened at Auto-fit" banner, gave RF's hard limit as the fraction 1, and kept "All four parameters are
locked" after a lock was released. The Tune page runs under AppTest; the saved-tunings store is a temporary file.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import fit_messages, state  # noqa: E402
from willans_core import TUNED_PARAMETERS  # noqa: E402
from willans_core.fitting import BoundHit  # noqa: E402

TUNE = str(ROOT / "pages/2_Tune.py")
#: Names that are code, not words: a message must never show them.
CODE_NAMES = (*TUNED_PARAMETERS, "udds", "hwfet", "cutoff_mps", "max_regen_w")
#: A catalogue vehicle whose opening Auto-fit is exact but outside the plausible ranges (2012 Azure Transit Connect).
IMPLAUSIBLE_CATALOGUE = "epa-2012-azd-connect4-1"


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def run(vehicle_id: str) -> AppTest:
    at = AppTest.from_file(TUNE, default_timeout=60)
    at.query_params["vehicle"] = vehicle_id
    at.run()
    assert not at.exception
    return at


def messages(at: AppTest) -> list[str]:
    return [m.value for m in (*at.success, *at.warning, *at.info)]


def assert_words(text: str) -> None:
    assert "% %" not in text, text
    for name in CODE_NAMES:
        assert name not in text, (name, text)


def test_the_autofit_message_of_the_model_x_reads_in_the_pages_words():
    at = run("tesla-model-x-lr-2019")
    at.button(key="w_autofit").click().run()
    [message] = [m for m in messages(at) if m.startswith("Auto-fit:")]
    assert_words(message)
    # METHOD.md §9: the Model X's exact fit has ME 98.4 % and RF 74 %, outside the plausible 86-98 % and 75-95 %.
    assert "marginal efficiency ME 98.40 %, above its plausible range (86 % to 98 %)" in message
    assert "regen fraction RF 74.00 %, below its plausible range (75 % to 95 %)" in message
    assert message.endswith("Residuals: City +0.000 %, Highway +0.000 %.")


def test_the_opening_banner_of_a_catalogue_vehicle_reads_in_the_pages_words():
    at = run(IMPLAUSIBLE_CATALOGUE)
    [banner] = [m for m in messages(at) if m.startswith("Opened at Auto-fit")]
    assert_words(banner)
    assert "regen fraction RF 68.00 %, below its plausible range (75 % to 95 %)" in banner


def test_all_locked_goes_when_a_lock_is_released():
    at = run("bmw-i3-2017")
    p = at.session_state[state.PARAMS]
    at.session_state[state.TUNE_WIDGET] = {
        "seq": "t:1",
        "params": {n: p[n] for n in TUNED_PARAMETERS},
        "locks": list(TUNED_PARAMETERS),
    }
    at.run()
    at.button(key="w_autofit").click().run()
    assert any(m.startswith("All four parameters are locked") for m in messages(at))
    at.session_state[state.TUNE_WIDGET] = {
        "seq": "t:2",
        "params": {n: p[n] for n in TUNED_PARAMETERS},
        "locks": ["offset_w"],
    }
    at.run()
    assert not any(m.startswith("All four parameters are locked") for m in messages(at)), messages(at)


@pytest.mark.parametrize(
    ("hit", "words"),
    [
        (
            BoundHit(parameter="regen_fraction", kind="hard-upper", value=1.0, limit=1.0),
            "regen fraction RF at its hard upper limit 100 %",
        ),
        (BoundHit(parameter="offset_w", kind="hard-lower", value=0.0, limit=0.0), "offset at its hard lower limit 0 W"),
        (
            BoundHit(parameter="accessory_w", kind="below-plausible", value=183.94, limit=300.0),
            "accessory load 183.9 W, below its plausible range (300 W to 850 W)",
        ),
        (
            BoundHit(parameter="marginal_efficiency", kind="plausible-bound", value=0.98, limit=0.98),
            "marginal efficiency ME at the edge of its plausible range (98 %)",
        ),
    ],
)
def test_each_kind_of_bound_in_words(hit, words):
    assert fit_messages.bound_text(hit) == words
