"""Hostile input to the library and the CLI: JSON that could blow the stack, cycles that creep, paths that are
too long, files whose content must not be echoed, Ctrl-C, and "-0".

Each test failed on c061ce6 (RecursionError or ValueError from json.loads, "9.16e+302 Wh/mi", OSError
Errno 36, the first line of the file in the message, a 33-line traceback, "offset_w": -0.0).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from support import run_cli

from willans_core import CycleDataError, ParameterError, PowertrainParams, cycle_from_csv, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
BMW = "bmw-i3-2017"


# ---- JSON within limits ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"[" * 19_000, "nests 19000 levels deep"),
        (b"1" * 5000, "a number 5000 characters long"),
        (b'{"marginal_efficiency": ' + b"9" * 5000 + b"}", "a number 5000 characters long"),
        (b"{not json", "not valid JSON"),
    ],
    ids=["19000-brackets", "5000-digit-number", "5000-digit-value", "not-json"],
)
def test_a_parameter_file_that_could_blow_the_stack_gets_a_message(data, match):
    from ui import export

    with pytest.raises(ParameterError, match=match):
        export.params_from_json(data, load_vehicle(BMW).preset)


def test_a_custom_link_of_3999_brackets_is_refused_with_a_reason():
    from ui import state

    inputs, error = state.custom_from_link("[" * 3999)
    assert inputs == state.CUSTOM_DEFAULTS
    assert error == "its vehicle data nests 3999 levels deep; at most 8 are allowed"


def test_json_limits_count_nesting_outside_strings_only():
    from willans_core import limits

    assert limits.json_depth_and_longest_number('{"a": "[[[[[[[[[[[[ 123456789"}') == (1, 0)
    assert limits.json_depth_and_longest_number("[[1.5e-3, -2]]") == (2, 6)
    assert limits.loads_json('{"name": "[[[[[[[[[[[["}', what="x", max_chars=100) == {"name": "[[[[[[[[[[[["}


# ---- cycles ---------------------------------------------------------------------------------------------------


def test_a_cycle_that_creeps_a_few_atoms_is_refused():
    creep = "time_s,speed_mph\n" + "".join(f"{t},1e-300\n" for t in range(101))
    with pytest.raises(CycleDataError, match=r"covers 4.47e-299 m; a cycle that moves must cover at least 0.1 m"):
        cycle_from_csv(creep, name="creep.csv")
    standing = "time_s,speed_mph\n" + "".join(f"{t},0\n" for t in range(11))
    assert cycle_from_csv(standing, name="parked.csv").distance_m == 0.0, "standing still stays a valid cycle"


def test_the_cli_refuses_the_creeping_cycle_in_one_line(capsys, tmp_path):
    path = tmp_path / "creep.csv"
    path.write_text("time_s,speed_mph\n" + "".join(f"{t},1e-300\n" for t in range(101)), encoding="utf-8")
    status, out, err = run_cli(capsys, "simulate", "--vehicle", BMW, "--cycle", str(path))
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1 and "at least 0.1 m" in err


# ---- the CLI ----------------------------------------------------------------------------------------------------


def test_a_5000_character_cycle_path_is_a_one_line_exit_2(capsys):
    status, out, err = run_cli(capsys, "simulate", "--vehicle", BMW, "--cycle", "c" * 5000)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and len(err) < 400, err[:400]
    assert "neither a built-in id" in err


def test_an_error_never_quotes_the_content_of_a_file_read_by_path(capsys, tmp_path):
    secret = "root:$6$SECRETHASH:20228:0:99999:7:::"
    for content in (f"{secret}\n", f"time_s,speed_mph\n0,0\n1,{secret}\n", f"time_s,{secret}\n0,0\n1,1\n"):
        path = tmp_path / "shadow"
        path.write_text(content, encoding="utf-8")
        status, _out, err = run_cli(capsys, "simulate", "--vehicle", BMW, "--cycle", str(path))
        assert status == 2 and len(err.strip().splitlines()) == 1, err
        assert "SECRET" not in err and "root" not in err, err
        assert "not quoted" in err, err


def test_sigint_exits_130_with_one_line():
    """A real SIGINT while a command runs (raised by the command itself, so it lands mid-command, every time)."""
    script = textwrap.dedent(
        """
        import signal, sys
        from willans_core import cli

        # A process started in the background by a non-interactive shell inherits SIGINT ignored, and Python then
        # installs no handler of its own: set Python's default one, as an interactive terminal gets it.
        signal.signal(signal.SIGINT, signal.default_int_handler)

        real = cli.fleet_results

        def interrupted(*args, **kwargs):
            signal.raise_signal(signal.SIGINT)  # Python's handler raises KeyboardInterrupt here
            return real(*args, **kwargs)

        cli.fleet_results = interrupted
        sys.exit(cli.main(["fleet", "--json"]))
        """
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 130, done.stderr[-2000:]
    assert done.stderr.strip() == "interrupted" and done.stdout == ""


def test_negative_zero_is_zero_in_parameters_and_the_cli_json(capsys):
    params = PowertrainParams(marginal_efficiency=0.9, offset_w=-0.0, accessory_w=-0.0, regen_fraction=-0.0)
    assert str(params.offset_w) == "0.0" and str(params.regen_fraction) == "0.0"
    status, out, _err = run_cli(
        capsys, "simulate", "--vehicle", BMW, "--cycle", "udds", "--offset-w", "-0", "--regen-fraction", "-0", "--json"
    )
    assert status == 0
    assert "-0.0" not in out, [line for line in out.splitlines() if "-0.0" in line]
    assert json.loads(out)["params"]["offset_w"] == 0.0
