"""`rtcli model margins`: the JSON document, the tables, the messages and exit codes."""

from __future__ import annotations

import json

import pytest

from rtcli.core.control.parameters import GAIN_NAMES
from tests.cli.test_commands import rtcli
from tests.physics import default_profile


def margins_json(*args: str) -> dict:  # type: ignore[type-arg]
    code, out, err = rtcli("model", "margins", "--json", *args)
    assert code == 0 and err == ""
    return json.loads(out)  # type: ignore[no-any-return]


def test_json_holds_every_point_and_every_loop() -> None:
    """By default both stroke ends, 0 and 50 kg; per point each of the six gains with its
    margins, the poles (Hz, damping, axis, |z|) and the turntable's mode."""
    doc = margins_json()
    assert doc["schema"] == "rtcli.margins/1"
    assert (doc["profile"], doc["model"], doc["sample_time"], doc["delay"]) == (
        "rt-robot",
        "simulation",
        0.007,
        0,
    )
    pd = default_profile().controller.pd
    assert doc["gains"] == dict(zip(GAIN_NAMES, pd.as_array().tolist(), strict=True))
    assert doc["units"]["kp_arm"] == "V/m" and doc["units"]["kd_turntable"] == "V s/rad"
    assert [(p["x"], p["load"]) for p in doc["points"]] == [
        (-0.27, 0.0),
        (0.365, 0.0),
        (-0.27, 50.0),
        (0.365, 50.0),
    ]
    for point in doc["points"]:
        assert point["stable"] is True and 0.0 < point["spectral_radius"] < 1.0
        assert set(point["loops"]) == set(GAIN_NAMES)
        for loop in point["loops"].values():
            assert set(loop) == {"gain_margin", "lower_gain_margin"}
            assert loop["gain_margin"] > 1.0
        assert {"rotation", "translation"} == {p["axis"] for p in point["poles"]}
        frequencies = [p["frequency"] for p in point["poles"]]
        assert frequencies == sorted(frequencies)
        assert all(p["magnitude"] < 1.0 and 0.0 < p["damping"] <= 1.0 for p in point["poles"])
        mode = point["turntable_mode"]
        assert mode["axis"] == "rotation" and 0.0 < mode["damping"] < 0.2


def test_points_and_delay_as_asked() -> None:
    """A one-sample delay costs margin: every gain's margin shrinks, at mid-stroke, 20 kg."""
    now = margins_json("--x", "0", "--load", "20")
    late = margins_json("--x", "0", "--load", "20", "--delay", "1")
    assert [(p["x"], p["load"]) for p in now["points"]] == [(0.0, 20.0)]
    assert late["delay"] == 1
    (a,), (b,) = now["points"], late["points"]
    for gain in GAIN_NAMES:
        if b["stable"]:
            assert b["loops"][gain]["gain_margin"] < a["loops"][gain]["gain_margin"]
        else:
            assert b["loops"][gain] == {"gain_margin": None, "lower_gain_margin": None}


def test_tables_name_every_gain_and_point() -> None:
    code, out, err = rtcli("model", "margins", "--load", "50")
    assert code == 0 and err == ""
    assert "Gain margins" in out and "Closed-loop poles" in out
    for gain in GAIN_NAMES:
        assert gain in out
    assert "-0.270 m" in out and "+0.365 m" in out and "50 kg" in out
    assert " 0 kg" not in out
    assert "×" in out and "turntable mode" in out


def test_help_has_an_example() -> None:
    code, out, _ = rtcli("model", "margins", "--help")
    assert code == 0 and "Example:" in out and "rtcli model margins --load 50" in out


def test_same_command_same_output() -> None:
    assert rtcli("model", "margins", "--json")[1] == rtcli("model", "margins", "--json")[1]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--x", "0.4"), "--x 0.4 m: outside the stroke [-0.27, 0.365] m"),
        (("--load", "51"), "--load 51 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (("--load", "-1"), "--load -1 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (("--delay", "2"), "--delay 2: expected 0 or 1 (samples)"),
    ],
)
def test_bad_values_exit_1_with_one_error_line(args: tuple[str, ...], message: str) -> None:
    code, out, err = rtcli("model", "margins", *args)
    assert code == 1 and out == ""
    assert err == f"Error: {message}\n"


def test_a_malformed_number_is_a_usage_error() -> None:
    for text in ("far", "nan"):  # not a number, not a finite one: the command line's
        code, _, err = rtcli("model", "margins", "--x", text)
        assert code == 2 and "--x" in err
